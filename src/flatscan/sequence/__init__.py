"""Capture sequences: one flat frame for every frame of a face, all in one (s, t) plane.

Each frame is flattened as a single scan is (:func:`flatscan.run.process_scan`),
then brought into the reference frame's plane: by default its surface is
registered to the reference's in 3D (:mod:`flatscan.sequence.register`) and
its vertices take the reference's (s, t) by closest point
(:mod:`flatscan.sequence.transfer`, :mod:`flatscan.sequence.align3d`), so
there is one flattening for all; with ``register: 2d`` by a rigid motion of
the plane found from the flat textures (:mod:`flatscan.sequence.align`).
Either way a small dense residual may follow;
its ``st_map.exr``, flat texture and mesh ``vt`` are rewritten in that plane
and ``OUT/sequence/`` gets the aligned textures, their mean, median and
coverage count, a contact sheet, an MP4, ``alignment.csv``, the
registration residual maps and the frames as one textured ``surface.obj``
(:func:`flatscan.sequence.run.flatten_sequence`).

``flatscan sequence CONFIG_OR_FOLDER --out OUT`` (:mod:`flatscan.cli.sequence`): a folder's scan sub-folders
are the frames (name order); a YAML is a sequence config
(:mod:`flatscan.sequence.config`). Exit codes: 0 every frame aligned into the
mean; 1 some frame failed or is left out of the mean; 2 bad config or input
(the reference failed, no frames ...); 130 interrupted.
"""

from flatscan.core._lazy import lazy_exports

_EXPORTS = {"flatten_sequence": "flatscan.sequence.run"}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
