"""Regenerate the sample captures in this folder: ``python scans/make_samples.py``.

Each sample is a textured range image as a scanner would deliver it: an EXR
depth image (``Z`` channel, metres), a PNG texture on the same grid and a
``scan.yaml`` sidecar, at 200 x 200 (the paper's 40,000 vertices). The
surfaces are defined in :mod:`flatscan.synthetic`:

* ``cylinder`` -- the paper's Fig. 4, an orthographic side view of R = 0.1 m;
* ``sinsin`` -- the paper's Fig. 11 graph surface ``z = A sin(x) sin(y)``;
* ``face`` -- a face-like surface seen by a pinhole camera at 0.6 m.
"""

from pathlib import Path

from flatscan import synthetic

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    for name, scan in (("cylinder", synthetic.cylinder()), ("sinsin", synthetic.sinsin()),
                       ("face", synthetic.face())):
        synthetic.write_scan_folder(scan, HERE / name)
    for p in sorted(HERE.glob("*/*")):
        print(f"{p.relative_to(HERE)}: {p.stat().st_size / 1024:.0f} KB")
