# Model A with its spring's stiffness free (jumpopt design). The paper gives no rating for the spring
# or the cable; the limit below is an *inferred* stand-in for a builder's own spring, chosen near the
# nominal jump's own use (peak 116 N at the deepest squat, 53.4 mm extension, measured): replace it
# with the rating of the spring you would buy. Free the other design quantities the same way
# (robot.spring.pretension_N, the pulley radii and natural angles, robot.motor.gear_ratio).
extends: model_a.yaml
name: Model A design
design:
  free:
    robot.spring.stiffness_N_per_mm: [0.0, 10.0]
  max_spring_force_N: 150.0          # inferred: a spring rated 1.3x the nominal jump's peak force
