# Monte Carlo over the sea: nav_waves (depth held at 5 m, on the estimate, the plant in the waves) with
# the sea state 4's significant height, peak period and direction drawn, each run its own realisation.
name: sea
description: >
  Depth keeping at 5 m and 2 m/s under sea state 4, Hs x U[1.25, 2.5] m, Tp x U[6.1, 15.2] s (the sea
  state's ranges), the waves going anywhere (U[-pi, pi]), with the wave filter; hydrodynamics +/-10 %.
  A run fails when it loses the vehicle (its envelope), pitches beyond 20 degrees or strays 2 m.
runs: 40
seed: 11
scenarios: [nav_waves]
controllers: [mpc, gs]
dispersions:
  hydrodynamics_rel: 0.1
  mass_rel: 0.02
  buoyancy_rel: 0.02
  current_max_mps: 0.0
  noise: {depth_m: 0.0, attitude_rad: 0.0, rate_rad_s: 0.0, velocity_mps: 0.0}
  waves: {hs_m: [1.25, 2.5], tp_s: [6.1, 15.2], direction_rad: [-3.14159, 3.14159]}
criteria:
  pitch_max_abs_rad: {max: 0.35}
  depth_error_max_m: {max: 2.0}
