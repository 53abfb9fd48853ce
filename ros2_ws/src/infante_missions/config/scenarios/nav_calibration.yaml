name: nav_calibration
description: >
  A DVL calibration leg and the survey after it, flown on the estimate. The unit is drawn from
  config/sensor_spreads.yaml (the DVL's scale factor, three misalignment angles, sound speed and
  lever arm as built; the pressure depth's offset, density and atmosphere; the IMU's scale factors,
  bias instability and the earth's rate); the filter carries the calibration states with the
  spreads as their prior, and is told the drawing's lever arm and the latitude. For its first
  465 s the vehicle runs on the surface (a depth of 0 as its pressure sensor gives it, so that a
  unit's depth offset of tenths of a metre does not put the antenna, out of the water to 0.3 m,
  under it; GNSS at 1 Hz, a DGNSS of 0.5 m per axis) down a 400 m leg, a turn and back: the
  calibration leg, under the 10 minutes an operator gives it. At 465 s, in the turn, it dives to
  15 m and flies three more legs on DVL, IMU and pressure alone; the run ends as the survey does.
  Drift is measured on the straight legs flown without a fix.
duration_s: 1290
controllers: [mpc, gs]
initial: {depth_m: 0.0, speed_mps: 2.0, heading_rad: 0.0}
navigation: estimated
sensors:
  water_depth_m: 60.0
  initial_position_sigma_m: 1.0
  dispersed_errors: true
  calibration_states: true
  gnss_horizontal_noise_m: 0.5
guidance:
  path: lawnmower
  lawnmower_start_north_m: 0.0
  lawnmower_start_east_m: 0.0
  lawnmower_heading_rad: 0.0
  lawnmower_leg_length_m: 400.0
  lawnmower_spacing_m: 100.0
  lawnmower_legs: 5
  lawnmower_turn_right: true
  fillet_radius_m: 50.0
  lookahead_m: 20.0
  guidance_law: los
  depth_profile: steps
  depth_m: 0.0
  depth_steps: [465.0, 15.0]
  speed_mps: 2.0
mpc: {preset: tuned}
