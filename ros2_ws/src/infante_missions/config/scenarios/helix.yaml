name: helix
description: >
  A helix: the 100 m circle (as circle_depth) flown while the depth goes from 10 m to 40 m,
  10 m per lap (a descent of about 0.032 m/s at 2 m/s); ALOS with the crab compensated.
duration_s: 1000
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
guidance:
  path: helix
  circle_center_north_m: 0.0
  circle_center_east_m: 100.0
  circle_radius_m: 100.0
  circle_clockwise: true
  helix_depth_per_lap_m: 10.0
  lookahead_m: 20.0
  depth_m: 10.0
  depth_final_m: 40.0
  speed_mps: 2.0
mpc: {preset: tuned}
