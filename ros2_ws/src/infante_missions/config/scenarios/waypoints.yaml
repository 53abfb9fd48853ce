name: waypoints
description: >
  Waypoint lines with sharp corners: a 300 m by 200 m box flown clockwise from the start, each
  leg left at a 30 m circle of acceptance, the heading setpoint turning at most U / 30 m (with
  that yaw rate fed forward); 2 m/s at 12 m, slowing to 1.5 m/s from t = 300 s.
duration_s: 600
controllers: [mpc, gs]
initial: {depth_m: 12.0, speed_mps: 2.0, heading_rad: 0.0}
guidance:
  path: waypoints
  waypoints: [0.0, 0.0, 300.0, 0.0, 300.0, 200.0, 0.0, 200.0, 0.0, 0.0]
  acceptance_radius_m: 30.0
  turn_radius_m: 30.0
  lookahead_m: 20.0
  depth_profile: constant
  depth_m: 12.0
  speed_mps: 2.0
  speed_final_mps: 1.5
  speed_ramp_start_s: 300.0
  speed_ramp_end_s: 320.0
mpc: {preset: tuned}
