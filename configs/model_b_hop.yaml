# Model B hopping (issue 32): one period of a vertical hop, apex to apex (descent, touchdown as a plastic impact,
# one stance that lands and pushes again, flight up), every state periodic; per hop the least positive work of the
# motors at a CoG apex of 450 mm (ours: between the standing CoG and the 487 mm single-jump optimum).
extends: model_b.yaml
name: Model B hop
problem:
  task: hop
  # the energy objectives feed on free inner controls (the period's audit 4 % off); linear controls close it
  linear_controls: true
hop:
  apex_height_mm: 450
  objective: positive_work
