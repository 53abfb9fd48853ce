name: nav_dvl_dropout
description: >
  A 60 s DVL dropout (t = 60-120 s, as in aeration or over a steep slope) on a 400 m leg at 15 m,
  flown on the estimate from a start known to 0.1 m (so that what the dropout adds shows): the IMU carries the velocity alone with the accelerometer biases the
  filter learnt in the first minute. The estimate must stay inside its own 3 sigma and the
  depth (held by the pressure sensor) within 0.2 m.
duration_s: 180
sensors: {water_depth_m: 60.0, initial_position_sigma_m: 0.1, dvl_dropouts: [[60.0, 120.0]]}
controllers: [mpc, gs]
initial: {depth_m: 15.0, speed_mps: 2.0, heading_rad: 0.0}
navigation: estimated
guidance:
  path: lawnmower
  lawnmower_leg_length_m: 400.0
  lawnmower_spacing_m: 100.0
  lawnmower_legs: 2
  fillet_radius_m: 50.0
  lookahead_m: 20.0
  guidance_law: los
  depth_profile: constant
  depth_m: 15.0
  speed_mps: 2.0
mpc: {preset: tuned}
