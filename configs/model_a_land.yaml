# Model A, the whole motion (issue 31): the jump, then on through touchdown (a plastic impact) and a landing
# stance to rest; the objective is the jump's (eq. 46 at the apex), the landing a constraint.
extends: model_a.yaml
name: Model A land
problem:
  task: jump_and_land
robot:
  motor:
    # inferred (the paper gives none): a K044050-class kit rotor, ~25 mm across, 50 mm stack, J = m r^2 / 2
    rotor_inertia_kg_m2: 1.5e-5
