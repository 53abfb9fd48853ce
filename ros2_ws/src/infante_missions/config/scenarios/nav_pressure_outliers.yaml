name: nav_pressure_outliers
description: >
  A burst of 10 pressure readings 5 m too deep (t = 60 s, 1 s at 10 Hz: a pressure spike, a
  fouled port) on a 400 m leg at 15 m, flown on the estimate: the Mahalanobis gate rejects all
  ten and the depth is undisturbed.
duration_s: 120
sensors: {water_depth_m: 60.0, pressure_outliers: [[60.0, 10, 5.0]]}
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
