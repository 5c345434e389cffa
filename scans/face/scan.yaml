# Synthetic face at 0.6 m seen by a pinhole depth camera; background has zero depth.
range: range.exr
texture: texture.png
camera: {fx: 600, fy: 600, cx: 99.5, cy: 99.5}
invalid: {zero: true, max_depth: 1.0}
