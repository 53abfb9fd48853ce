name: current
description: >
  The circle_depth mission under a 0.3 m/s current towards the east (a fraction of the
  forward speed that makes the circle's sides asymmetric).
duration_s: 600
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
current: {north_mps: 0.0, east_mps: 0.3, down_mps: 0.0}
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
