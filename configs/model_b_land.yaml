# Model B, the whole motion (issue 31): the jump, then on through touchdown (a plastic impact) and a landing
# stance to rest; the objective is the jump's (eq. 46 at the apex), the landing a constraint.
extends: model_b.yaml
name: Model B land
problem:
  task: jump_and_land
robot:
  motor:
    # inferred (the paper gives none): Parker K044050 read as a 44 mm kit motor with a 0.50 in (12.7 mm) stack;
    # its rotor taken as a solid steel-and-magnet cylinder 22 mm across: m ~ 38 g, J = m r^2 / 2 ~ 2.3e-6
    rotor_inertia_kg_m2: 2.3e-6
