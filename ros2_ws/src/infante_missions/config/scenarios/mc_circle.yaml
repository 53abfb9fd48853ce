name: mc_circle
description: >
  A Monte Carlo case on the path: the first 200 s of the 100 m circle (as circle_depth) at
  2 m/s with one 6 m depth change (10 m to 16 m) at t = 20 s while turning.
duration_s: 200
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
guidance:
  path: circle
  circle_center_north_m: 0.0
  circle_center_east_m: 100.0
  circle_radius_m: 100.0
  circle_clockwise: true
  lookahead_m: 20.0
  depth_profile: step
  depth_m: 10.0
  depth_final_m: 16.0
  depth_start_s: 20.0
  speed_mps: 2.0
mpc: {preset: tuned}
