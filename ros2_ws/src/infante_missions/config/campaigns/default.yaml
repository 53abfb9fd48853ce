# The default Monte Carlo campaign (scripts/robustness.py without a file): both controllers on
# the 8 m depth change, plant dispersed around the nominal model the controllers keep.
name: default
description: >
  Hydrodynamic coefficients +/-20 %, mass and buoyancy +/-2 %, a horizontal current of random
  direction up to 0.3 m/s, sensor noise; an 8 m depth change at 2 m/s.
runs: 200
seed: 1
scenarios: [mc_depth_step]
controllers: [mpc, gs]
dispersions:
  hydrodynamics_rel: 0.2
  mass_rel: 0.02
  buoyancy_rel: 0.02
  current_max_mps: 0.3
  current_gm_sigma_mps: 0.0
  current_gm_time_constant_s: 60.0
  fin_lag_rel: 0.0
  speed_rel: 0.0
  noise: {depth_m: 0.02, attitude_rad: 0.001, rate_rad_s: 0.001, velocity_mps: 0.01}
criteria:
  depth_overshoot_pct: {max: 5.0}
  steady_state_error_m: {max: 0.1}
  pitch_max_abs_rad: {max: 0.35}
