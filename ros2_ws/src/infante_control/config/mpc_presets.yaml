# MPC presets. Weights are the seed's w (eq. 19; squared in the cost). Units: depth m,
# angles rad, rates rad/s, fins rad. Vertical outputs: [z, theta, q]; soft: [theta, q].
# Heading outputs: [psi, r]; soft: [r].
seed:
  # As printed in the seed: Hp = 10, Hu = 2 at 0.01 s (0.1 s of prediction), rate weight
  # 0.3993 on the inputs, output weight 0.246 on depth and pitch rate, no input weight,
  # pitch within +/-0.2 rad, pitch rate within +/-20 rad/s. No terminal cost (MATLAB has none).
  description: "the seed paper's MPC, as printed"
  vertical:
    sample_time_s: 0.01
    prediction_horizon: 10
    control_horizon: 2
    output_weights: [0.246, 0.0, 0.246]
    input_weights: [0.0, 0.0]
    input_rate_weights: [0.3993, 0.3993]
    soft_limits: [0.2, 20.0]
    terminal_cost: false
    # Solver settings (not the seed's design, only what it takes to solve its QPs faithfully):
    # over 0.1 s of prediction the fins barely move the depth, so the cost's gradient is
    # ~1e-5 and a 1e-4 tolerance returns noise (the plan then depends on the formulation).
    # At 1e-7 both QP forms agree with a 1e-9 reference. The slack rides its bound here, which
    # converges better unscaled.
    solver_eps_abs: 1.0e-7
    solver_eps_rel: 1.0e-7
    max_iterations: 4000
    slack_scale: 1.0
  heading:
    sample_time_s: 0.01
    prediction_horizon: 10
    control_horizon: 2
    output_weights: [0.246, 0.0]
    input_weights: [0.0]
    input_rate_weights: [0.3993]
    soft_limits: [20.0]
    terminal_cost: false
    solver_eps_abs: 1.0e-7
    solver_eps_rel: 1.0e-7
    max_iterations: 4000
    slack_scale: 1.0
tuned:
  description: "designed here: 10 Hz, 2 s horizon with LQR terminal cost, depth profile with dive pitch, pitch kept inside 0.2 rad"
  # Depth setpoints pass a profile (rate 0.225 U, i.e. 0.45 m/s at 2 m/s; 0.1 m/s^2) with a dive
  # pitch feed-forward of at most 0.15 rad (see depth_reference.py).
  reference:
    max_rate_per_speed: 0.225
    max_accel_mps2: 0.1
    max_dive_pitch_rad: 0.15
  vertical:
    sample_time_s: 0.1
    prediction_horizon: 20
    control_horizon: 3
    output_weights: [1.0, 4.0, 1.0]
    input_weights: [0.3, 0.3]
    input_rate_weights: [1.0, 1.0]
    soft_limits: [0.18, 0.3]
    terminal_cost: true
    # OSQP tolerances: the applied fins are then within 2.4e-3 rad of the exact QP solution
    # (measured over the pulse case against eps = 1e-8; see the README).
    solver_eps_abs: 1.0e-3
    solver_eps_rel: 1.0e-3
  heading:
    sample_time_s: 0.1
    prediction_horizon: 10
    control_horizon: 2
    output_weights: [2.0, 2.0]
    input_weights: [0.3]
    input_rate_weights: [1.0]
    soft_limits: [0.15]
    terminal_cost: true
    # the terminal target follows the turn (steady turning at the reference's rate), so the
    # heading does not lag a circle's ramp (0.37 m of cross-track on the 100 m circle without)
    ramp_target: true
    solver_eps_abs: 1.0e-3
    solver_eps_rel: 1.0e-3
