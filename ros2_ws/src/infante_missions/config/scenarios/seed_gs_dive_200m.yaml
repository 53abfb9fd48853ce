name: seed_gs_dive_200m
description: >
  The seed's Fig. 12: a commanded 200 m dive (10 m to 210 m at t = 10 s) at 2 m/s, heading
  held north.
duration_s: 480
controllers: [gs, mpc]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
guidance:
  path: none
  depth_profile: step
  depth_m: 10.0
  depth_final_m: 210.0
  depth_start_s: 10.0
  speed_mps: 2.0
