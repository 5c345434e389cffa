# Every real capture in ../shared/scans (see its README.md and each SOURCE.md), described by inline
# sidecars: the shared folder is read-only and nothing is written into it.
#
#   flatscan validate configs/real.yaml
#   flatscan run configs/real.yaml          # outputs in ../out/real/<scan>/
#
# Keys beyond configs/reference.yaml come from the real-capture input stages (flatscan.sources.range.sidecar_keys):
#   texture_camera: colour from a separate, calibrated camera (X_color = R X_depth + T);
#   depth_window:   keep depths within `width` metres behind the nearest surface (a low percentile);
#   cleanup:        median_outlier, min_island, fill_holes, smooth -- counts go to metrics.json;
#   range: *.ply (Cyberware range grid), *.pcd (organized PCL cloud), *.obj (grid mesh with pixel vt).
#
# A folder holding several captures is listed once per capture (frame), each with its own name.
scans:
  # Kinect v1 face at ~0.87 m, depth and RGB from separate cameras (calibration_biwi.txt:
  # rgb_K, rgb_R, rgb_T in mm). roi: the head, down to the chin; depth_window: the face and ears.
  - path: ../../shared/scans/biwi-kinect-face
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
  - path: ../../shared/scans/biwi-kinect-face              # frame 2, the same calibration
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
  # Cyberware 3030MS laser range grid (the paper's setting), metres, no colour, no camera needed.
  # Its z is a coordinate, not a distance from the scanner: 0 is a valid value.
  - path: ../../shared/scans/stanford-bunny-rangegrid
    name: bunny-bun000
    sidecar:
      range: bun000.ply
      invalid: {zero: false}
      cleanup: {min_island: 100}

  # A depth-camera face saved as an OBJ grid mesh (mm); the grid comes from the vt coordinates and
  # the real texture is the 512x512 PNG the vt index (the .mtl names a blank image).
  - path: ../../shared/scans/realsense-face-mesh
    name: realsense-face
    sidecar:
      range: realsense_face3_sf2_deep_input.obj
      depth_scale: 0.001
      texture: realsense_face3_sf2_deep.png
      cleanup: {min_island: 100, fill_holes: {max_area: 30}}

  # TUM RGB-D frame (Kinect, registered colour, depth = value / 5000 m): an office, no face.
  - path: ../../shared/scans/tum-rgbd-frame
    name: tum-frame
    sidecar:
      range: TUM_depth.png
      depth_scale: 0.0002
      texture: TUM_color.png
      camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5}
      cleanup: {median_outlier: {size: 5, threshold: 0.03}, min_island: 200}

  # PrimeSense depth-only frame of a person (mm, intrinsics assumed 525/525/319.5/239.5): the face
  # is cut out of the head-and-torso capture by the roi and a depth window behind the nearest surface.
  - path: ../../shared/scans/tum-rgbd-frame
    name: primesense-person-face
    sidecar:
      range: person_depth_primesense.png
      depth_scale: 0.001
      camera: {fx: 525, fy: 525, cx: 319.5, cy: 239.5}
      roi: {rows: [15, 150], cols: [280, 420]}
      depth_window: {width: 0.15}
      cleanup: {median_outlier: {size: 5, threshold: 0.01}, min_island: 200, fill_holes: {max_area: 30}}

  # OpenNI frame (PCL test data): registered 640x480 depth (mm) and RGB TIFFs; a laptop and a box.
  - path: ../../shared/scans/pcl-openni-rgbd
    name: openni-frame
    sidecar:
      range: frame_20121214T142255.814212_depth.tiff
      depth_scale: 0.001
      texture: frame_20121214T142255.814212_rgb.tiff
      camera: {fx: 525, fy: 525, cx: 320, cy: 240}         # frame_20121214T142255.814212.xml
      cleanup: {median_outlier: {size: 5, threshold: 0.03}, min_island: 200}

  # PCL organized stereo cloud (metres, NaN = no data, colour from rgba): a mug on a table.
  - path: ../../shared/scans/pcl-openni-rgbd
    name: pcl-mug-cloud
    sidecar:
      range: table_scene_mug_stereo_textured.pcd
      cleanup: {median_outlier: {size: 5, threshold: 0.03}, min_island: 200}

out: ../out/real
executor: processes
defaults:
  chessboard: {square: 0.01}
  outputs: [all]
