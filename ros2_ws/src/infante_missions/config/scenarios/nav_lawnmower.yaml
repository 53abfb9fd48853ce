name: nav_lawnmower
description: >
  The lawnmower survey (four 200 m legs 100 m apart at 15 m) flown on the navigation filter's
  estimate, not on the truth: IMU with its AHRS, DVL bottom track over a 60 m deep floor, a
  pressure sensor; no GNSS under water. The start is known to 1 m per axis (a fix before the
  dive). The report compares the estimate with the truth: drift as % of distance travelled,
  depth and heading error RMS, NEES against its 95 % chi-square band, the true cross-track.
duration_s: 640
controllers: [mpc, gs]
initial: {depth_m: 15.0, speed_mps: 2.0, heading_rad: 0.0}
navigation: estimated
sensors: {water_depth_m: 60.0, initial_position_sigma_m: 1.0}
guidance:
  path: lawnmower
  lawnmower_start_north_m: 0.0
  lawnmower_start_east_m: 0.0
  lawnmower_heading_rad: 0.0
  lawnmower_leg_length_m: 200.0
  lawnmower_spacing_m: 100.0
  lawnmower_legs: 4
  lawnmower_turn_right: true
  fillet_radius_m: 50.0
  lookahead_m: 20.0
  guidance_law: los
  depth_profile: constant
  depth_m: 15.0
  speed_mps: 2.0
mpc: {preset: tuned}
