name: nav_water_track
description: >
  Bottom lock lost for 60 s, the DVL's water track carrying the velocity through it. The lawnmower at
  15 m in a 0.29 m/s current (0.25 north, 0.15 east), flown on the estimate; the DVL gives water track
  beside its bottom track (0.5 % of speed +/- 5 mm/s), and the filter carries the current, which bottom
  and water track together observe. From 200 s to 260 s there is no bottom lock (beyond its range, or
  a slope its beams lose: here a dropout, the seabed's geometry is issue 44's); the water track and
  the current estimate carry the velocity on, and the horizontal error stays inside its 3 sigma.
duration_s: 400
controllers: [mpc, gs]
initial: {depth_m: 15.0, speed_mps: 2.0, heading_rad: 0.0}
current: {north_mps: 0.25, east_mps: 0.15, down_mps: 0.0, gm_sigma_mps: 0.0, gm_time_constant_s: 60.0}
navigation: estimated
sensors:
  water_depth_m: 60.0
  initial_position_sigma_m: 1.0
  dvl_dropouts: [[200.0, 260.0]]
  water_track_noise: [0.005, 0.005]
guidance:
  path: lawnmower
  lawnmower_start_north_m: 0.0
  lawnmower_start_east_m: 0.0
  lawnmower_heading_rad: 0.0
  lawnmower_leg_length_m: 300.0
  lawnmower_spacing_m: 100.0
  lawnmower_legs: 3
  lawnmower_turn_right: true
  fillet_radius_m: 50.0
  lookahead_m: 20.0
  guidance_law: los
  depth_profile: constant
  depth_m: 15.0
  speed_mps: 2.0
mpc: {preset: tuned}
