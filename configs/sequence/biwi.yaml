# The two Biwi Kinect frames (../shared/scans/biwi-kinect-face) as a capture sequence, described by
# inline sidecars exactly as in configs/real.yaml (depth camera + calibrated colour camera).
#
#   flatscan sequence configs/sequence/biwi.yaml          # outputs in out/biwi-sequence/
#
# The frames share every sidecar key but the two file names.
sequence:
  - path: ../../../shared/scans/biwi-kinect-face
    name: biwi-face-0
    sidecar:
      range: depth/frame_00000.png
      depth_scale: 0.001                 # mm
      texture: rgb/frame_00000.png       # the RGB camera's own 640x480 image
      camera: {fx: 575.816, fy: 575.816, cx: 320.0, cy: 240.0}   # intrinsics.txt (depth camera)
      texture_camera:
        fx: 517.679
        fy: 517.679
        cx: 320.0
        cy: 240.5
        R: [[0.999947, 0.00432361, 0.00929419],
            [-0.00446314, 0.999877, 0.0150443],
            [-0.009228, -0.015085, 0.999844]]
        T: [-24.0198, 5.8896, -13.2308]
        units: mm
      roi: {rows: [172, 318], cols: [298, 408]}
      depth_window: {width: 0.12}
      cleanup:
        median_outlier: {size: 5, threshold: 0.01}
        min_island: 200
        fill_holes: {max_area: 30}
        smooth: {sigma: 1.0, depth_sigma: 0.01}
  - path: ../../../shared/scans/biwi-kinect-face
    name: biwi-face-2
    sidecar:
      range: depth/frame_00002.png
      depth_scale: 0.001                 # mm
      texture: rgb/frame_00002.png
      camera: {fx: 575.816, fy: 575.816, cx: 320.0, cy: 240.0}   # intrinsics.txt (depth camera)
      texture_camera:
        fx: 517.679
        fy: 517.679
        cx: 320.0
        cy: 240.5
        R: [[0.999947, 0.00432361, 0.00929419],
            [-0.00446314, 0.999877, 0.0150443],
            [-0.009228, -0.015085, 0.999844]]
        T: [-24.0198, 5.8896, -13.2308]
        units: mm
      roi: {rows: [172, 318], cols: [298, 408]}
      depth_window: {width: 0.12}
      cleanup:
        median_outlier: {size: 5, threshold: 0.01}
        min_island: 200
        fill_holes: {max_area: 30}
        smooth: {sigma: 1.0, depth_sigma: 0.01}
reference: biwi-face-0
out: ../../out/biwi-sequence
defaults:
  chessboard: {square: 0.01}
  outputs: [all]
