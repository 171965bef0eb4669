# The robot of "A Legged Robot With Thigh Bi-Articular Muscle-Tendon Complex" (shared by Model A and B).
# Every number from the paper names its table or equation; numbers the paper lacks are marked
# "inferred" with the reason (docs/modelling.md). Units are in the key names; the loader converts to
# SI once. The problem, solver, verification, baseline and statics settings have their defaults in
# one place, src/jumpopt/config/schema.py (reference: docs/config-reference.md); set them here only to change them.
name: base
robot:
  # Table 1. CoG offsets (x_g, z_g) relative to each link's proximal joint (eq. 9: arctan, not atan2).
  links:
    body:  {cog_x_mm: 0.00700, cog_z_mm: 4.30,  mass_g: 616,  inertia_kg_m2: 3.84e-4}   # Table 1, eta = 0
    thigh: {length_mm: 100, cog_x_mm: 4.90,  cog_z_mm: 7.98,   mass_g: 404,  inertia_kg_m2: 3.65e-4}  # Table 1, eta = 1
    shin:  {length_mm: 90,  cog_x_mm: -17.3, cog_z_mm: -0.320, mass_g: 36.4, inertia_kg_m2: 4.14e-5}  # Table 1, eta = 2
    rl:    {length_mm: 90,  cog_x_mm: -39.9, cog_z_mm: 0.0,    mass_g: 11.9, inertia_kg_m2: 1.68e-5}  # Table 1, eta = 3
    foot:  {length_mm: 88,  cog_x_mm: 12.2,  cog_z_mm: -1.19,  mass_g: 30.9, inertia_kg_m2: 2.28e-5}  # Table 1, eta = 4
  # L5 of eqs (13), (16). Inferred: 30 mm gives the 235 mm leg of §II-C (docs/modelling.md).
  parallel_link_offset_mm: 30
  joints:
    # Ranges of motion: §II-C. Stop coefficients: Table 2 (eq. 31).
    hip:  {min_deg: -110, max_deg: 102, stop_kp_Nm_per_rad_pow_1_2: 100, stop_kd_Nm_s_per_rad: 0.5}
    knee: {min_deg: 39,   max_deg: 129, stop_kp_Nm_per_rad_pow_1_2: 100, stop_kd_Nm_s_per_rad: 5}
  spring:
    stiffness_N_per_mm: 2.1          # §II-C: spring constant 2.1 N/mm
    # Inferred: 4.2 N gives the paper's 0.199 J (§IV-D) at the initial posture (docs/modelling.md).
    pretension_N: 4.2
    hip_pulley_radius_mm: 13.5       # §II-C: r1 = 13.5 mm
    knee_pulley_radius_mm: 13.5      # §II-C: r2 = 13.5 mm
    hip_natural_angle_deg: 32.5      # §II-C: theta10
    knee_natural_angle_deg: 39.0     # §II-C: theta20
  motor:
    # Parker K044050-8Y (§II-C) with a 5:1 planetary gear.
    resistance_ohm: 1.787            # §III-B: R = 1.787 ohm
    torque_constant_Nm_per_A: 0.04   # §III-B: K_T = 0.04 Nm/A
    # Inferred: K_e = K_T in SI units (ideal brushless motor; docs/modelling.md).
    back_emf_constant_V_s_per_rad: 0.04
    # Inferred: the K044050 catalogue's peak torque (docs/modelling.md).
    peak_torque_Nm: 0.66
    # Inferred: the lowest common bus with eq. (40)'s flat top, e > 29.5 V (docs/modelling.md).
    supply_voltage_V: 36
    gear_ratio: 5                    # §II-C: reduction ratio 5
    torque_margin: 0.8               # §IV-C: bounds at 80 % of the motor's maximum torque
  friction_coefficient: 0.69         # §IV-C, eq. (42): mu measured between toe and ground
  gravity_m_per_s2: 9.81             # standard gravity (inferred: the paper writes g without a value)

initial_posture:                     # §IV-C: phi = 0 deg, theta1 = 28 deg, theta2 = 85 deg
  body_angle_deg: 0
  hip_deg: 28
  knee_deg: 85
