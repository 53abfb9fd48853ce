name: nav_surfacing
description: >
  A surfacing for a GNSS fix: after a long dead reckoning the position is known to 20 m per axis
  only; at t = 30 s the vehicle rises from 10 m to 0.2 m, where the antenna is out of the water
  and the receiver gives fixes (2.5 m per axis, 1 Hz). Within 5 s of the first fix the
  horizontal error is back inside the fix's own 95 % radius (2.45 x 2.5 m).
duration_s: 150
sensors: {water_depth_m: 60.0, initial_position_sigma_m: 20.0}
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
navigation: estimated
guidance:
  path: lawnmower
  lawnmower_leg_length_m: 400.0
  lawnmower_spacing_m: 100.0
  lawnmower_legs: 2
  fillet_radius_m: 50.0
  lookahead_m: 20.0
  guidance_law: los
  depth_profile: steps
  depth_m: 10.0
  depth_steps: [30.0, 0.2]
  speed_mps: 2.0
mpc: {preset: tuned}
