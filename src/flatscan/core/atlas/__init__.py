"""Atlases: a surface that cannot be one disk cut into charts, each flattened by the paper's method, packed in one image.

:func:`flatscan.core.atlas.segment.segment_charts` cuts the surface into
disk charts, :func:`flatscan.core.atlas.build.build_atlas` flattens each one
(:func:`flatscan.core.flatten.flatten` on the chart) and packs them
(:func:`flatscan.core.atlas.pack.pack_charts`, xatlas's packer).
"""
