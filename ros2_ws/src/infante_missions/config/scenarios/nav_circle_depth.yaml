name: nav_circle_depth
description: >
  The mission flown on the navigation estimate (IMU + AHRS, DVL over an 80 m floor, pressure; the
  start known to 1 m): follow a 100 m radius circle clockwise (centre 100 m east of the start,
  line-of-sight guidance with 20 m lookahead) at 2 m/s while the depth steps
  10 -> 20 m (t = 60 s), 20 -> 15 m (t = 300 s) and 15 -> 25 m (t = 450 s).
duration_s: 600
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
guidance:
  path: circle
  circle_center_north_m: 0.0
  circle_center_east_m: 100.0
  circle_radius_m: 100.0
  circle_clockwise: true
  lookahead_m: 20.0
  depth_profile: steps
  depth_m: 10.0
  depth_steps: [60.0, 20.0, 300.0, 15.0, 450.0, 25.0]
  speed_mps: 2.0
navigation: estimated
sensors: {water_depth_m: 80.0, initial_position_sigma_m: 1.0}
