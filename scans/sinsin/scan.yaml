# z = A sin(x) sin(y) graph surface (paper Fig. 11), orthographic range image.
range: range.exr
texture: texture.png
camera:
  pixel_pitch: [0.00100502513, 0.00100502513]
