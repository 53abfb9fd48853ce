# A wider campaign: everything the default disperses, plus a Gauss-Markov current, fin lag
# +/-30 %, speed +/-15 %, and the circle as a second scenario.
name: wide
description: >
  Default dispersions plus a Gauss-Markov current (0.05 m/s, 60 s), fin lag +/-30 % and
  speed +/-15 %; the depth change and a 200 s stretch of the 100 m circle.
runs: 500
seed: 7
scenarios: [mc_depth_step, mc_circle]
controllers: [mpc, gs]
dispersions:
  hydrodynamics_rel: 0.2
  mass_rel: 0.02
  buoyancy_rel: 0.02
  current_max_mps: 0.3
  current_gm_sigma_mps: 0.05
  current_gm_time_constant_s: 60.0
  fin_lag_rel: 0.3
  speed_rel: 0.15
  noise: {depth_m: 0.02, attitude_rad: 0.001, rate_rad_s: 0.001, velocity_mps: 0.01}
criteria:
  # overshoot anywhere after the step, a current's later push past the setpoint included; the
  # first-peak figure is the step response's own (both must hold; depth_wander_m, the largest
  # error once settled, is in the results beside them)
  depth_overshoot_pct: {max: 5.0}
  depth_overshoot_first_peak_pct: {max: 5.0}
  steady_state_error_m: {max: 0.1}
  pitch_max_abs_rad: {max: 0.35}
