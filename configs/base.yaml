# The robot of "A Legged Robot With Thigh Bi-Articular Muscle-Tendon Complex" (shared by Model A and B).
# Every number from the paper names its table or equation; numbers the paper lacks are marked
# "inferred" with the reason. Units are in the key names; the loader converts to SI once.
name: base
robot:
  # Table 1. CoG offsets (x_g, z_g) are relative to each link's proximal joint. Eq. (9) takes
  # psi = arctan(z_g / x_g) (not atan2), so every link's CoG lies on the distal side of its proximal
  # joint: e.g. the RL's CoG sits 39.9 mm down its 90 mm length, the shin's 17.3 mm below the knee.
  links:
    body:  {cog_x_mm: 0.00700, cog_z_mm: 4.30,  mass_g: 616,  inertia_kg_m2: 3.84e-4}   # Table 1, eta = 0
    thigh: {length_mm: 100, cog_x_mm: 4.90,  cog_z_mm: 7.98,   mass_g: 404,  inertia_kg_m2: 3.65e-4}  # Table 1, eta = 1
    shin:  {length_mm: 90,  cog_x_mm: -17.3, cog_z_mm: -0.320, mass_g: 36.4, inertia_kg_m2: 4.14e-5}  # Table 1, eta = 2
    rl:    {length_mm: 90,  cog_x_mm: -39.9, cog_z_mm: 0.0,    mass_g: 11.9, inertia_kg_m2: 1.68e-5}  # Table 1, eta = 3
    foot:  {length_mm: 88,  cog_x_mm: 12.2,  cog_z_mm: -1.19,  mass_g: 30.9, inertia_kg_m2: 2.28e-5}  # Table 1, eta = 4
  # L5 of eqs (13), (16). Inferred (not in the paper): 30 mm makes the leg 235 mm long at full knee
  # extension (§II-C) and puts the toe under the hip at the initial posture phi = 0, theta1 = 28 deg,
  # theta2 = 85 deg (§IV-C).
  parallel_link_offset_mm: 30
  joints:
    # Ranges of motion: §II-C. Stop coefficients: Table 2 (eq. 31).
    hip:  {min_deg: -110, max_deg: 102, stop_kp_Nm_per_rad_pow_1_2: 100, stop_kd_Nm_s_per_rad: 0.5}
    knee: {min_deg: 39,   max_deg: 129, stop_kp_Nm_per_rad_pow_1_2: 100, stop_kd_Nm_s_per_rad: 5}
  spring:
    stiffness_N_per_mm: 2.1          # §II-C: spring constant 2.1 N/mm
    # Inferred (not in the paper): 4.2 N makes eq. (3) give the paper's 0.199 J (§IV-D) at the
    # initial posture theta1 = 28 deg, theta2 = 85 deg.
    pretension_N: 4.2
    hip_pulley_radius_mm: 13.5       # §II-C: r1 = 13.5 mm
    knee_pulley_radius_mm: 13.5      # §II-C: r2 = 13.5 mm
    hip_natural_angle_deg: 32.5      # §II-C: theta10
    knee_natural_angle_deg: 39.0     # §II-C: theta20
    # Inferred (a numerical choice, not physics): width of the smooth max that makes the cable's
    # slack/taut switch continuously differentiable for IPOPT; its effect is measured (README).
    smoothing_width_mm: 0.2
  motor:
    # Parker K044050-8Y (§II-C) with a 5:1 planetary gear.
    resistance_ohm: 1.787            # §III-B: R = 1.787 ohm
    torque_constant_Nm_per_A: 0.04   # §III-B: K_T = 0.04 Nm/A
    # Inferred: K_e = K_T in SI units (V s/rad = Nm/A for an ideal brushless motor).
    back_emf_constant_V_s_per_rad: 0.04
    # Inferred: the K044050 catalogue's peak torque (the paper names the motor, not the number).
    peak_torque_Nm: 0.66
    # Inferred: the lowest common supply for which eq. (40) has the flat top the paper describes:
    # K_T e / R > tau_max needs e > 29.5 V; 36 V is the next common bus voltage.
    supply_voltage_V: 36
    gear_ratio: 5                    # §II-C: reduction ratio 5
    torque_margin: 0.8               # §IV-C: bounds at 80 % of the motor's maximum torque
  friction_coefficient: 0.69         # §IV-C, eq. (42): mu measured between toe and ground
  gravity_m_per_s2: 9.81             # standard gravity (inferred: the paper writes g without a value)

initial_posture:                     # §IV-C: phi = 0 deg, theta1 = 28 deg, theta2 = 85 deg
  body_angle_deg: 0
  hip_deg: 28
  knee_deg: 85

statics:
  knee_step_deg: 1                   # §III-B: the knee angle was changed by 1 deg

problem:
  scheme: hermite-simpson
  stance_intervals: 80
  flight_intervals: 40
  # Inferred (numerical, measured in the README): right after takeoff the light shank is thrown
  # against its range limit and reverses within ~3 ms; a uniform flight mesh (7 ms intervals) cannot
  # resolve it, and the scheme's error there creates energy the optimiser turns into height. A
  # geometric flight mesh, last interval 3x the first (first ~4 ms), resolves it while keeping the
  # late flight (where Model B whips its leg to level beta) fine enough; 7x left Model B's energy
  # residual at 1.01 %.
  stance_mesh_ratio: 1
  flight_mesh_ratio: 3
  # Inferred bounds on the free phase durations: wide enough not to bind (the paper's control
  # time was 0.6 s, §IV-C).
  stance_duration_min_s: 0.05
  stance_duration_max_s: 0.6
  flight_duration_min_s: 0.02
  flight_duration_max_s: 0.6
  guesses: [medium, deep]
  # Inferred (numerical choices, effect measured in the README): a small torque regularisation
  # (weight times the integral of tau1^2 + tau2^2) removes chattering on flat directions (the flight
  # leg motion only matters through beta at the apex); the toe stays loaded by >= 1 N before takeoff
  # so the optimum can be replayed open loop.
  torque_regularization_per_Nm2_s: 1.0e-4
  # flight: the leg's motion only matters through beta at the apex, so it is damped harder
  flight_torque_regularization_per_Nm2_s: 1.0e-3
  min_normal_force_N: 1.0
  # Inferred (numerical, measured in the README): Hermite-Simpson's midpoint controls are free
  # (torques linear on each half interval, kinked at the midpoint). Where f_z rides its 1 N margin early in stance they rang
  # (node/midpoint alternation of +-0.012 Nm), and Model B's open-loop replay drifted 1.4 deg into
  # the hip stop and slipped. A small cost on the midpoint's offset from the node average removes
  # the ringing (height -0.2 %). linear_controls: true removes it exactly but converges from below
  # (Model B 486.3 mm at 80 + 40, 494.1 mm at 160 + 80).
  midpoint_control_weight_per_Nm2_s: 0.1
  linear_controls: false
  # Inferred (design margins, not from the paper; effect measured in the README): the optimum rides
  # the friction cone and the joint ranges, and an open-loop replay that meets the eq. (31) stops or
  # the cone's edge slips. The optimiser keeps 3 deg inside the stops and uses 0.9 mu.
  joint_limit_margin_deg: 3
  friction_safety_factor: 0.9
  objective:
    kind: paper                      # eq. (46); "height" maximises h_max alone
    height_weight: 0.8               # eq. (46): w1
    inclination_weight: 0.2          # eq. (46): w2

solver:
  expand: true
  ipopt:                             # passed through to IPOPT as ipopt.<key>
    tol: 1.0e-8
    max_iter: 3000
    print_level: 0
    # Inferred (numerical, measured in benchmarks/ and the README): the monotone (Fiacco-McCormick)
    # barrier needs fewer iterations here (Model A 224 against 410 for the adaptive one) and none of
    # the adaptive strategy's extra back-solves; MUMPS with the AMF ordering factorises this KKT
    # system ~25 % faster than its automatic choice. Both reach the same optima.
    mu_strategy: monotone
    mumps_pivot_order: 2
  # Added when a solve starts from an earlier solution (--warm-start, --refine). Inferred
  # (numerical, measured in the README): a small barrier and bound push keep IPOPT at the given
  # optimum; with the defaults (mu_init 0.1) the iterate is pushed off its active bounds and wanders,
  # in one case to another local optimum (40 + 20 mesh: 34-54 iterations instead of 163-227).
  warm_start_ipopt:
    mu_init: 1.0e-6
    bound_push: 1.0e-8
    bound_frac: 1.0e-8

baseline:
  degree: 3                          # §IV-C: n = 3
  last_index: 13                     # §IV-C: N = 13 (14 control points per joint)
  control_time_s: 0.6                # §IV-C: T_control = 0.6 s
  # Not stated in the paper (inferred): which 2n = 6 control points are fixed. We fix the first 3
  # to the holding torque (p_0 is the holding torque, §IV-C; p_1 = p_2 = p_0 start the motion from
  # rest with zero torque rate) and the last 3 to zero (the torque fades out by T_control).
  fixed_start_points: 3
  fixed_end_points: 3
  fixed_end_value: zero
  starts: 64
  workers: 2
  seed: 0
  max_iterations: 30
  rtol: 1.0e-3                       # §IV-C: ode45 relative error 0.001
  atol: 1.0e-3                       # §IV-C: absolute error bound 0.001
  max_time_s: 1.0
  # Inferred budgets (ours, not the paper's): simulations per local optimisation, and RK45 rhs
  # evaluations per simulation (past it the trial counts as failed: stiff joint-stop chatter).
  max_simulations_per_start: 150
  max_rhs_per_simulation: 4000
