# Model A on the fast settings (measured in the README): 60 + 30 Hermite-Simpson intervals with the
# joint ranges also held between the points, which pass every check of the default (replay,
# friction and torque ratios, energy residual, joint ranges on a fine resample, doubled mesh), and
# the NLP's functions compiled into a cache by a C compiler (about 25 s the first time for a new
# design or mesh; later solves load the library). 40 + 20 intervals would be faster but fail the
# checks: the state interpolant leaves the joint ranges between the points, and holding it inside
# moves the doubled-mesh height by more than 1 %.
extends: model_a.yaml
problem:
  stance_intervals: 60
  flight_intervals: 30
  joint_ranges_between_points: true
solver:
  codegen: true
