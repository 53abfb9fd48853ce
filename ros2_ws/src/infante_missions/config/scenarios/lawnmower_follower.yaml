name: lawnmower_follower
description: >
  The lawnmower survey of `lawnmower` (four 200 m legs 100 m apart at 15 m, corners rounded with
  50 m arcs) followed by the seed's Lyapunov/backstepping path follower (guidance_law lyapunov):
  a virtual target moves along the path, the follower backsteps through the sway-yaw coupling to
  the rudder, controls the surge with the thrust, and adapts the yaw model's coefficients; the
  depth controller keeps the bow and stern planes. Its yaw-rate reference takes the path's
  curvature averaged over 10 m around the target, so the vehicle turns into each arc before the
  target reaches it (scripts/follower_goals.py measures the overshoot past each new segment).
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
  guidance_law: lyapunov
  depth_profile: constant
  depth_m: 15.0
  speed_mps: 2.0
mpc: {preset: tuned}
