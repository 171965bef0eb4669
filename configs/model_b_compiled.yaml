# Model B on the default mesh (Hermite-Simpson 80 + 40) with the NLP's functions compiled and cached
# (docs/fastest-path.md).
extends: model_b.yaml
solver:
  codegen: true
