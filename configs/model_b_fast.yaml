# Model B on the fast settings: 60 + 30 intervals with the joint ranges also held between the points
# (passes every verification check; its doubled mesh moves the height by 1.0 %, at the criterion's threshold)
# and the NLP's functions compiled and cached (docs/performance.md).
extends: model_b.yaml
problem:
  stance_intervals: 60
  flight_intervals: 30
  joint_ranges_between_points: true
solver:
  codegen: true
