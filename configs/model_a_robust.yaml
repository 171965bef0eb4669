# Model A planned for a robot that differs from the model (docs/tracking.md): the margins that the
# tracking trials under mismatch (jumpopt track) measured as the fixes for their failures.
extends: model_a.yaml
name: Model A (robust)
problem:
  # inferred (measured, docs/tracking.md): the free-fall squat at the 1 N default lifts the toe early
  # under mismatch (masses +-10 %, guide friction); 10 N removes every early liftoff
  min_normal_force_N: 10
  # inferred (measured): the takeoff reaches the knee's range at ~60 rad/s; under mismatch the tracked
  # knee runs past the plan's into the stop: 6 deg leaves 10 % stop impacts, 8 deg 6 %, 10 deg 1 %
  joint_limit_margin_deg: 8
  # inferred (measured): the leg swinging at the apex hits a stop right after it
  apex_joint_speed_max_rad_per_s: 2
  # inferred: the robot's mu may be 20 % below the model's (tracking.mismatch.friction_min_fraction 0.8)
  friction_safety_factor: 0.75
