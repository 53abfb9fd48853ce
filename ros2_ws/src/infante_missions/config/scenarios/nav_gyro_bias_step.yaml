name: nav_gyro_bias_step
description: >
  The z-gyro's bias jumps by 0.01 deg/s (1.75e-4 rad/s, 36 deg/h: a shock) at t = 60 s on a
  400 m leg at 15 m, flown on the estimate: the AHRS heading makes the new bias observable, the
  filter learns it and the heading error stays small.
duration_s: 180
sensors: {water_depth_m: 60.0, gyro_bias_steps: [[60.0, 0.0, 0.0, 1.75e-4]]}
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
