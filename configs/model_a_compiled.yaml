# Model A on the default mesh (Hermite-Simpson 80 + 40, which meets the doubled-mesh criterion) with the
# NLP's functions compiled and cached (docs/fastest-path.md: the fastest verified path for Model A).
extends: model_a.yaml
solver:
  codegen: true
