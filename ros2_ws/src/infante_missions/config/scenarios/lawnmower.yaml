name: lawnmower
description: >
  A lawnmower survey at 15 m: four 200 m legs 100 m apart, the first due north from the start,
  each next one to the east and flown back; the corners rounded with 50 m arcs (followed as the
  circle is, with the yaw-rate feed-forward U/R). Plain LOS with the crab compensated: on
  calm-water straights nothing is left for ALOS or ILOS to adapt to, and what they learn in each
  turn they carry into the next leg (the report compares the three laws here).
duration_s: 640
controllers: [mpc, gs]
initial: {depth_m: 15.0, speed_mps: 2.0, heading_rad: 0.0}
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
