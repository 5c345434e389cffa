"""Sidecar keys contributed by optional input stages.

Maps a key of ``scan.yaml`` to ``validator(value, path, problems, line)``,
whose result lands in ``Sidecar.extra[key]``. Stages that add keys (colour
from a separate camera, clean-up filters, depth windows) register them here.
"""

EXTRA_KEYS: dict = {}
