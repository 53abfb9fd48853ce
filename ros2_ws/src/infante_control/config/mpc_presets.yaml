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
  heading:
    sample_time_s: 0.01
    prediction_horizon: 10
    control_horizon: 2
    output_weights: [0.246, 0.0]
    input_weights: [0.0]
    input_rate_weights: [0.3993]
    soft_limits: [20.0]
    terminal_cost: false
tuned:
  description: "designed here: 10 Hz, 2 s horizon with LQR terminal cost, pitch kept inside 0.2 rad"
  vertical:
    sample_time_s: 0.1
    prediction_horizon: 20
    control_horizon: 3
    output_weights: [1.0, 4.0, 1.0]
    input_weights: [0.3, 0.3]
    input_rate_weights: [1.0, 1.0]
    soft_limits: [0.18, 0.3]
    terminal_cost: true
  heading:
    sample_time_s: 0.1
    prediction_horizon: 10
    control_horizon: 2
    output_weights: [2.0, 2.0]
    input_weights: [0.3]
    input_rate_weights: [1.0]
    soft_limits: [0.15]
    terminal_cost: true
