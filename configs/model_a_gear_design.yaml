# Model A with its gear ratio free (jumpopt design): the trade of torque (gamma tau_M) against speed
# (omega_n / gamma) in the motor's envelope, eqs (39)-(41). The model, as the paper's eq. (28), has no
# rotor inertia: the reflected gamma^2 J_rotor that penalises high ratios is missing, so the optimum
# is an upper estimate of the ratio worth building.
extends: model_a.yaml
name: Model A gear design
design:
  free:
    robot.motor.gear_ratio: [2.0, 15.0]
