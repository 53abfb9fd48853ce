name: nav_waves
description: >
  Depth held at 5 m under sea state 4 (Hs 1.88 m, Tp 8.8 s, JONSWAP, long-crested), 2 m/s into the
  waves (head seas: the waves go south, the vehicle north), flown on the estimate. The pressure sensor
  reads the waves' dynamic pressure (most of a metre of head at 5 m); the estimator's wave states
  (Fossen's second-order wave model at the encounter frequency) take it out of the depth. The plant
  feels the waves too (their flow and first-order loads, waves.loads; false: the pressure alone).
duration_s: 300
controllers: [mpc, gs]
initial: {depth_m: 5.0, speed_mps: 2.0, heading_rad: 0.0}
navigation: estimated
sensors: {water_depth_m: 60.0, initial_position_sigma_m: 1.0}
waves: {sea_state: ss4, direction_rad: 3.141592653589793, seed: 0, wave_filter: true, loads: true}
guidance:
  path: none
  heading_rad: 0.0
  depth_profile: constant
  depth_m: 5.0
  speed_mps: 2.0
mpc: {preset: tuned}
