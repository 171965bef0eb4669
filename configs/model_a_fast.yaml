# Model A on the fast settings (measured in the README): 40 + 20 Hermite-Simpson intervals, which
# pass every check of the default (replay, friction and torque ratios, energy residual, doubled
# mesh), and the NLP's functions compiled into a cache by a C compiler (about 30 s the first time
# for a new design or mesh; later solves load the library).
extends: model_a.yaml
problem:
  stance_intervals: 40
  flight_intervals: 20
solver:
  codegen: true
