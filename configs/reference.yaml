# flatscan batch config: every key, with its default and what it means.
# Run with `flatscan run configs/reference.yaml`; check with `flatscan validate configs/reference.yaml`.
#
# Rules of the file:
# * Relative paths are relative to THIS file (scan paths, `out:`, `chessboard.image`); a sidecar's
#   own paths (`range:`, `texture:`) are relative to its scan folder.
# * YAML 1.2 scalars: `1e-3` is a number, only `true`/`false` are booleans (`no`, `yes`, `on`, `off`
#   stay strings), `010` is ten, duplicate keys are an error.
# * Unknown keys are errors that name the closest valid key; every problem is reported at once,
#   with file and line (`batch.yaml:12: scans[2].camera.fx: expected a positive number, got 'abc'`).
#   `flatscan run` exits with code 2 on any problem, before anything runs.
#
# Exit codes of `flatscan run`: 0 every scan ok (or up to date), 1 some scan failed, 2 config error,
# 130 interrupted (finished scans are kept; rerun to complete the rest).
#
# Output root layout:
#   OUT/<scan>/          one folder per scan, renamed into place only when complete:
#                        the pipeline's outputs plus
#     config.yaml        the resolved sidecar (a valid scan.yaml) and settings of this scan
#     run.json           resume key, input files (path, sha256, bytes), outputs, metrics, times
#   OUT/summary.csv      one row per scan: scan, status (ok | failed | skipped | interrupted), stage,
#   OUT/summary.json     error, seconds, folder, then the key metrics (n_vertices, stress1_pairs, ...)
#                        then one row per sequence: entry, status (ok | skipped | partial | failed), stage
#                        `sequence`, the frames left out or the error, seconds, folder, sequence_frames,
#                        sequence_in_mean (summary.json: its `sequences` list)
#   OUT/flatscan.log     the log of every run (appended), with tracebacks of unexpected errors
# A failed scan leaves no folder (a result of an earlier run stays untouched). A rerun skips a scan
# when OUT/<scan>/run.json has the same key: SHA-256 of the resolved sidecar and settings, of the
# input files' contents and of the flatscan version. `--force` redoes every scan.
# A sequence entry is skipped alike when its last run put every frame in the mean (same frames,
# inputs, settings, reference and align options).

# --- scans (required) ---------------------------------------------------------------------------
# A list; each entry is either
#   * a string: a scan folder (holding scan.yaml), a sidecar file, or a glob of them
#     (`../scans/*/`); a glob's matches must all be scans (folders inside `out:` are left out);
#   * a mapping with `path:` (folder, sidecar file or glob) and optionally
#       name:      the scan's output folder name (default: the sidecar's `name:`, else the folder's
#                  name); names must be unique; not for a glob matching several folders;
#       sidecar:   an inline sidecar: the whole scan.yaml, paths relative to `path`; the folder
#                  then needs no scan.yaml (this is how read-only captures are described);
#       any sidecar key (name, range, texture, channel, depth_scale, depth_is, camera, invalid,
#                  roi, max_pixels, texture_camera, depth_window, cleanup): merged over the scan's scan.yaml
#                  (or the inline sidecar); mappings merge key by key;
#       any settings key (as under `defaults:` below): overrides the defaults for this scan.
#   A capture (folder and range file) may be listed once; a folder holding several frames may be
#   listed once per frame, each entry with its own inline sidecar and name.
scans:
  - ../scans/cylinder                 # a folder with scan.yaml, default settings

  - path: ../scans/face               # a folder with scan.yaml, plus overrides
    name: face                        # output folder OUT/face/ (default: the folder's name)
    camera: {fx: 600.0, fy: 600.0, cx: 99.5, cy: 99.5}   # sidecar keys merged over scan.yaml
    invalid: {max_depth: 1.0}         #   (only max_depth changes; zero: true stays from scan.yaml)
    landmarks: {grid: [30, 30]}       # settings keys override `defaults:` for this scan
    refine: smacof

  - path: ../scans/sinsin             # a folder described by an inline sidecar
    sidecar:                          # the whole scan.yaml; paths relative to `path`
      name: sinsin                    # default: the folder's name
      range: range.exr                # required: EXR (depth channel or X/Y/Z grid), 16-bit PNG/TIFF depth
      texture: texture.png            # default: none (grey); colour on the same (row, col) grid
      channel: Z                      # EXR depth channel; default: X/Y/Z grid if present, else Z
      depth_scale: 1.0                # file units to metres; EXR default 1.0, required for integer depth
      depth_is: z                     # z (default) or ray (distance along the pixel's ray, pinhole only)
      camera:                         # needed for depth images: pinhole {fx, fy, cx, cy} in pixels of
        pixel_pitch: [0.00100502513, 0.00100502513]   # the full frame, or orthographic [dx, dy] metres
      invalid:                        # pixels that are no data (non-finite always is)
        zero: true                    # default true: depth 0 is invalid
        min_depth: null               # metres; default none
        max_depth: null               # metres; default none
      roi: {rows: [0, 200], cols: [0, 200]}   # default none; half-open pixel crop [start, stop)
      max_pixels: 100000000           # default 1e8: larger images are refused from their header

  # A mesh file (.obj or .ply; also matched by globs such as meshes/*.obj) is flattened by the
  # general-mesh pipeline (farthest-point landmarks, classical scaling, landmark MDS). It takes no
  # sidecar keys; its options go under `mesh_options:` (all optional, defaults shown), and settings
  # keys override `defaults:` as for any scan (`landmarks.count` is the number of farthest-point
  # landmarks; `landmarks.grid` and `interpolation` do not apply):
  #
  # - path: ../meshes/face.obj
  #   name: face-mesh                 # default: the file's stem
  #   mesh_options:
  #     texture: null                 # image overriding the one the OBJ's .mtl names (relative to the file)
  #     units: 1.0                    # metres per file unit, or m | cm | mm | um | in | ft
  #     nonmanifold: error            # or remove: drop the triangles on non-manifold edges
  #     cut_plane: null               # {normal: [nx, ny, nz], offset: d}: cut a closed surface open
  #     orientation: x                # s along the surface's x axis; or uv: follow the mesh's own UVs
  #     start_vertex: null            # file vertex index farthest-point sampling starts from
  #   landmarks: {count: 625}         # farthest-point landmarks (a setting, like refine:)
  #   refine: smacof

# --- out (required unless --out is given) --------------------------------------------------------
# Output root, relative to this file; `flatscan run --out DIR` overrides it. It may not be, lie
# inside or hold any input (a scan folder, a file a sidecar names, a mesh file): `validate` and
# `run` refuse it, naming both. A glob's matches inside it are never scans.
# `out:` (like any `scans:` entry) may be a URL: s3://bucket/prefix (pip install 'flatscan[s3]'),
# gs://, az://, memory://; file:// is a local path. Each scan's outputs are built in the worker's
# temporary folder and uploaded with its run.json last; a prefix holding objects flatscan did not
# write is refused (exit 2). See README, "Running at scale".
out: ../out/reference

# --- storage_options (default: none) -----------------------------------------------------------
# Passed to fsspec for every URL (for s3://, s3fs.S3FileSystem's options, e.g.
# {anon: true} or {client_kwargs: {region_name: eu-west-1}}). Credentials are best left to the
# standard places (AWS_* variables incl. AWS_ENDPOINT_URL, ~/.aws, the instance role); any given
# here are passed on and never printed, logged or written to run.json, metrics.json or the summary.
storage_options: {}

# --- allow_outside_paths (default: false) ----------------------------------------------------------
# Whether a sidecar may name files outside its scan folder (`../`, absolute paths, symbolic links
# leaving it); refused by default. The files read are recorded in each scan's run.json.
allow_outside_paths: false

# --- executor (default: processes) -------------------------------------------------------------
# A name or a mapping:
#   processes  worker processes on this machine, each running one scan at a time (memory is
#              bounded by the number of workers); a worker that dies fails only its scan;
#   serial     one scan after the other in the flatscan process;
#   dask       the same per-scan function on a Dask cluster: `address:` of a running scheduler
#              (its workers must see the scan and output paths), or else a LocalCluster on
#              127.0.0.1 (no dashboard) with `workers:` single-threaded worker processes.
#              Needs the extra: pip install 'flatscan[dask]'.
# `flatscan run --executor NAME --workers N` override these.
executor:
  type: processes                     # processes | serial | dask
  workers: null                       # default null: one per core (processes, dask LocalCluster)
  address: null                       # dask only, e.g. tcp://10.0.0.5:8786; null: a LocalCluster

# --- defaults: settings for every scan ----------------------------------------------------------
# Any subset; scans override them key by key. These are the defaults.
defaults:
  mesh:
    jump_factor: 5.0                  # cut triangles with an edge longer than k pixel footprints (> 0, .inf: never)
  landmarks:
    grid: [25, 25]                    # landmark sub-grid (rows, cols) in (u, v), each 2..200; or one integer
    count: 625                        # mesh files: farthest-point landmarks (>= 3; at most the vertices)
  geodesic:
    method: fmm                       # fmm (fast marching on the triangulated grid) or dijkstra (edge graph)
    max_vertices: 60000               # above this many mesh vertices the geodesics and the landmark flattening
                                      # run on a coarser level of the grid (>= 100; 0 or null: never)
  interpolation: landmark             # landmark (landmark MDS) or bilinear (the paper's Section VI patches)
  refine: injective                   # injective (default): after interpolation, a locally injective map --
                                      #   no flipped, no collapsed triangle -- minimising the landmark -> vertex
                                      #   geodesic stress plus a distortion barrier from a fold-free start
                                      #   (beyond the paper; on large captures at full resolution, with the
                                      #   distances of max_landmarks landmarks computed there); a map it cannot
                                      #   make fold-free (not a disk) gets a quality warning naming the folds.
                                      # none: the paper's exact method (classical scaling + interpolation).
                                      # smacof: stress majorization of the landmark layout (may fold).
  smacof:
    max_iter: 300                     # >= 1
    tol: 1.0e-6                       # > 0, relative stress change to stop at
  injective:                          # options of refine: injective
    mu: 0.4                           # > 0, weight of the distortion barrier (Sander's L2 stretch) vs the stress
    max_iter: 300                     # >= 1, iterations (untangling a folded start included)
    tol: 1.0e-5                       # > 0, relative energy change to stop at
    max_landmarks: 64                 # >= 3, landmarks of the stress term (a farthest-point subset of them)
    seed: 0                           # >= 0, seed of that subset
    max_vertices: 100000              # surfaces with more vertices are not refined (the verdict warns); null: no limit
    outlier_area: 10.0                # >= 1 or null: a triangle over this many times its neighbours' median area keeps no barrier weight
    boundary: guard                   # guard | barrier: no new boundary crossing from a clean start, or the start's crossings uncurled and a boundary barrier (slower)
  texture:
    pixel_size: auto                  # metres per flat-texture pixel (> 0), or auto (~ one input pixel)
    scale: 1.0                        # multiplies the auto pixel size (> 0)
    max_size: 4096                    # cap on the flat texture's larger side, pixels (16..65536)
  chessboard:
    square: 0.01                      # chessboard square side, metres (> 0)
    image: null                       # a flat image (relative to this file) mapped instead of the chessboard
  metrics:
    pair_samples: 20000               # vertex pairs for Stress-1 (>= 10)
    seed: 0                           # random seed of the pair sample (>= 0)
  quality:                            # thresholds of the quality verdict (above them: a warning)
    max_foldover_fraction: 0.05       # of the triangles flipped in (s, t)
    max_collapsed_area_fraction: 0.01 # of the surface area in collapsed triangles
    collapse_ratio: 1.0e-3            # a triangle is collapsed below this flat / surface area ratio
    max_inner_loop_ratio: 0.5         # longest inner boundary loop / outer loop length
    min_spectrum_share: 0.7           # share of the two kept classical-scaling eigenvalues (at most 1)
    max_dropped_fraction: 0.05        # of the vertices, in pieces the clean-up left out (the largest is flattened)
  atlas:                              # surfaces that are no disk: charts, each flattened, packed in one image
    mode: auto                        # auto (closed, handles, the inner-loop rule, a one map that folds or is
                                      # over disk_max_stretch), always, never (one map whatever the surface)
    max_vertices: 60000               # auto: a disk-like surface above this keeps its one map (an atlas of a
                                      # full-frame scene costs minutes; `mode: always` makes it anyway)
    disk_max_stretch: 1.5             # Sander L2 stretch above which a disk's one map gives way to an atlas
    max_stretch: 1.003                # Sander L2 stretch bound of every chart (a chart over it is split)
    max_curvature: 4.0                # steradians of Gaussian curvature a merged chart may hold
    sharp_angle_deg: 60.0             # creases (normals this far apart) are seams
    gutter: 2                         # texels between charts (one of its own for each side of a seam)
    chart_landmarks: 32               # farthest-point landmarks per chart
  outputs: [all]                      # all, or any of: flat_texture, chessboard_overlay, flat_chessboard,
                                      # st_map, mesh, landmarks, metrics, geodesic_vs_flat, distortion,
                                      # chart_ids, atlas_seams (these two: an atlas only)
