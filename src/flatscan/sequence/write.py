"""Write ``OUT/sequence/`` from the aligned frames (atomically, as one folder).

Files: ``aligned/<frame>.png`` (each frame's flat texture in the common
plane), ``mean.png`` / ``median.png`` (per texel over the frames in the
mean: the reference and the ``ok`` ones), ``count.png`` (uint8: how many of
those frames cover each texel) with ``count_map.png`` (the same as a colour
map), ``contact_sheet.png``, ``aligned.mp4``, ``alignment.csv``,
``sequence.json``, ``index.html`` and flatscan's ``run.json`` marker. With the
3D registration, ``registration/<frame>.exr`` (channel ``D``: each texel's
distance from the frame's registered surface to the reference's, metres; NaN
where the frame has no match there) and ``registration/<frame>.png`` (the same
as a colour map, 0 to ``registration_scale_mm`` of ``sequence.json``), and
``registration_sheet.png`` (all of them side by side), and ``surface.obj`` /
``surface.mtl``: the reference and the registered frames in the mean as one
surface (:func:`flatscan.sequence.align3d.sequence_surface`) textured by
``mean.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flatscan.sequence import outputs as so

__all__ = ["write_sequence_dir"]


def write_sequence_dir(folder: Path, names: list[str], ref: int, rows: list[dict], recs: dict, bounds, size, *,
                       fps: float, min_ecc: float, surface=None) -> list[str]:
    """Write the sequence folder; returns the files written (relative names).

    ``surface`` is ``(V, F, VT)`` of the sequence as one surface (3D registration), written as ``surface.obj``.
    """
    from flatscan.formats.images import write_png
    from flatscan.outputs import atomic_output_dir, write_json
    from flatscan.outputs.sequence_page import write_sequence_page

    order = sorted(recs)
    written = []
    with atomic_output_dir(folder) as tmp:
        (tmp / "aligned").mkdir()
        for i in order:
            write_png(tmp / "aligned" / f"{names[i]}.png", recs[i]["aligned"])
            written.append(f"aligned/{names[i]}.png")
        used = [i for i in order if rows[i]["in_mean"]]
        mean, median, count = so.texture_stats([recs[i]["aligned"] for i in used])
        write_png(tmp / "mean.png", mean)
        write_png(tmp / "median.png", median)
        write_png(tmp / "count.png", np.clip(count, 0, 255).astype(np.uint8))
        write_png(tmp / "count_map.png", so.count_image(count, len(used)))
        if surface is not None:
            from flatscan.formats.obj import write_textured_obj

            write_textured_obj(tmp / "surface.obj", *surface, "mean.png")
            written += ["surface.obj", "surface.mtl"]
        tiles = [(f"{names[i]} ({rows[i]['status']})", recs[i]["aligned"]) for i in order]
        tiles += [("mean", mean), ("median", median)]
        write_png(tmp / "contact_sheet.png", so.contact_sheet(tiles))
        so.write_video(tmp / "aligned.mp4", [(names[i], recs[i]["aligned"]) for i in order], fps=fps)
        so.write_alignment_csv(tmp / "alignment.csv", rows)
        maps = [(names[i], recs[i]["distance_map"]) for i in order if recs[i].get("distance_map") is not None]
        scale_mm = None
        if maps:
            from flatscan.formats.images import write_exr

            rms = [rows[i]["icp_rms_mm"] for i in order if rows[i].get("icp_rms_mm") is not None]
            scale_mm = max(0.5, float(np.ceil(6.0 * float(np.median(rms)))) / 2.0) if rms else 1.0
            (tmp / "registration").mkdir()
            tiles = []
            for name, d in maps:
                write_exr(tmp / "registration" / f"{name}.exr", {"D": d.astype(np.float32)})
                img = so.distance_image(d, scale_mm * 1e-3)
                write_png(tmp / "registration" / f"{name}.png", img)
                tiles.append((f"{name}", img))
                written += [f"registration/{name}.exr", f"registration/{name}.png"]
            write_png(tmp / "registration_sheet.png", so.contact_sheet(tiles))
            written.append("registration_sheet.png")
        all_cover = count == len(used)
        meta = {"reference": names[ref], "frames": names, "in_mean": [names[i] for i in used],
                "min_ecc": min_ecc, "canvas": {"bounds_st_m": list(bounds), "size": list(size),
                                               "pixel_size_m": (bounds[2] - bounds[0]) / size[1]},
                "texels_covered_by_all": int(all_cover.sum()),
                "registration_scale_mm": scale_mm,
                "rows": [{k: v for k, v in r.items() if k != "folder"} for r in rows],
                "rule": "st_ref = R(angle_deg) st_frame + (shift_s_m, shift_t_m); R = [[cos, -sin], [sin, cos]]"}
        write_json(tmp / "sequence.json", meta)
        written += ["mean.png", "median.png", "count.png", "count_map.png", "contact_sheet.png", "aligned.mp4",
                    "alignment.csv", "sequence.json"]
        write_sequence_page(tmp, meta)
        written.append("index.html")
        from flatscan.outputs.files import write_marker

        write_marker(tmp, "sequence", command="sequence", part="sequence outputs", reference=names[ref])
    return written
