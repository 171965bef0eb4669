# Model A solved by FATROP instead of IPOPT: the same transcription (Hermite-Simpson 80 + 40) emitted in
# stage order for FATROP's Riccati recursion (jumpopt.collocation.stagewise). Slower than IPOPT on the
# jump and less robust (docs/fastest-path.md, docs/linear-solvers.md); kept as the measured alternative.
extends: model_a.yaml
name: Model A (FATROP)
solver:
  name: fatrop
