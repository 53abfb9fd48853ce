name: circle_current
description: >
  Path following in a current: the 100 m radius circle of circle_depth at a constant 10 m,
  2 m/s through the water, under a 0.3 m/s current towards the east. The crab angle needed to
  hold the path turns with the vehicle around the circle; adaptive LOS with the measured crab
  compensated holds the path to a steady cross-track RMS of 0.03-0.05 m after the first lap.
duration_s: 800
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
  guidance_law: alos
  depth_profile: constant
  depth_m: 10.0
  speed_mps: 2.0
