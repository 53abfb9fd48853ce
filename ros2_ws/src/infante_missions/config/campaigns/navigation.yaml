# Monte Carlo over navigation: the DVL dropout scenario flown on the estimate, with the plant, the
# current and the vehicle's sensors dispersed (the filter stays tuned to sensors.yaml's figures).
name: navigation
description: >
  The 60 s DVL dropout on a 400 m leg, on the estimate: hydrodynamics +/-20 %, a current up to
  0.2 m/s, and the vehicle's own sensors off their datasheet (DVL noise, AHRS heading bias and
  noise, accelerometer and gyro biases x U[0.5, 1.5], pressure noise x U[0.7, 1.3]).
runs: 100
seed: 7
scenarios: [nav_dvl_dropout]
controllers: [mpc, gs]
dispersions:
  hydrodynamics_rel: 0.2
  mass_rel: 0.02
  buoyancy_rel: 0.02
  current_max_mps: 0.2
  noise: {depth_m: 0.0, attitude_rad: 0.0, rate_rad_s: 0.0, velocity_mps: 0.01}
  sensors:
    dvl.scale_noise: 0.5
    dvl.offset_noise: 0.5
    ahrs.heading_bias: 0.5
    ahrs.heading_noise: 0.5
    imu.accel_bias_initial: 0.5
    imu.gyro_bias_initial: 0.5
    pressure.accuracy_of_full_scale: 0.3
criteria:
  drift_max_pct: {max: 0.5}
  depth_error_rms_m: {max: 0.05}
  heading_error_rms_deg: {max: 0.5}
  outside_3sigma_fraction: {max: 0.01}
  depth_error_max_m: {max: 0.2}
