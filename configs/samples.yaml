# The README's main job: flatten every sample scan in ../scans/ (cylinder, sinsin, face) with the
# default settings (25x25 landmarks, fast marching, landmark MDS) into ../out/samples/<scan>/.
#
#   flatscan validate configs/samples.yaml     # check the config and that every input opens
#   flatscan run configs/samples.yaml          # rerun to resume; --force to redo
#
# Every key is documented in configs/reference.yaml.
scans:
  - ../scans/*/
out: ../out/samples
executor: processes
defaults:
  chessboard: {square: 0.01}    # 1 cm squares on the chessboard overlay
  outputs: [all]
