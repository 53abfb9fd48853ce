name: mc_depth_step
description: >
  The Monte Carlo case: an 8 m depth change (10 m to 18 m) at t = 5 s at 2 m/s, heading held
  north, 60 s. The default campaign disperses the plant and the water around it.
duration_s: 60
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
guidance:
  path: none
  heading_rad: 0.0
  depth_profile: step
  depth_m: 10.0
  depth_final_m: 18.0
  depth_start_s: 5.0
  speed_mps: 2.0
mpc: {preset: tuned}
