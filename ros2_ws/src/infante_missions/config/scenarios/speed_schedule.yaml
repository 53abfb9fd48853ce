name: speed_schedule
description: >
  Depth changes while the forward speed ramps from 1.0 to 2.5 m/s between t = 10 s and
  t = 210 s (the gain schedule's whole range): 10 -> 18 m at 40 s, back to 10 m at 120 s,
  18 m again at 200 s; heading held north.
duration_s: 300
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 1.0, heading_rad: 0.0}
guidance:
  path: none
  depth_profile: steps
  depth_m: 10.0
  depth_steps: [40.0, 18.0, 120.0, 10.0, 200.0, 18.0]
  speed_mps: 1.0
  speed_final_mps: 2.5
  speed_ramp_start_s: 10.0
  speed_ramp_end_s: 210.0
