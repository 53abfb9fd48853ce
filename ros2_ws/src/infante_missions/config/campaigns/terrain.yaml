# Monte Carlo over the seabed: terrain_survey (1 km, 10 m above the seabed, on the estimate) over seabeds
# drawn per run: a slope's grade, start and length, a ridge's height, width and place, a roughness.
name: terrain
description: >
  The 1 km survey at 2 m/s and 10 m of altitude over dispersed seabeds: a slope of -15 to +15 %
  starting 100-400 m along the track for 100-200 m, a ridge 3-12 m high and 15-40 m across
  500-900 m along, a roughness of 0-0.5 m RMS (its own seed per run); hydrodynamics +/-10 %. A run
  fails when it loses the vehicle (its envelope, or the hull on the seabed) or comes within 4 m of
  the seabed (the altitude mode's minimum).
runs: 50
seed: 13
scenarios: [terrain_survey]
controllers: [mpc, gs]
dispersions:
  hydrodynamics_rel: 0.1
  mass_rel: 0.02
  buoyancy_rel: 0.02
  current_max_mps: 0.1
  noise: {depth_m: 0.0, attitude_rad: 0.0, rate_rad_s: 0.0, velocity_mps: 0.0}
  seabed:
    slope_pct: [-15.0, 15.0]
    slope_from_m: [100.0, 400.0]
    slope_length_m: [100.0, 200.0]
    ridge_height_m: [3.0, 12.0]
    ridge_width_m: [15.0, 40.0]
    ridge_north_m: [500.0, 900.0]
    roughness_rms_m: [0.0, 0.5]
criteria:
  altitude_min_m: {min: 4.0}
  pitch_max_abs_rad: {max: 0.5}
