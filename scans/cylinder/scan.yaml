# Cylinder R = 0.1 m seen side-on by an orthographic range scanner (paper Fig. 4).
range: range.exr
channel: Z
texture: texture.png
camera:
  pixel_pitch: [0.000944414694, 0.000944414694]
