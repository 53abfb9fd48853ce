name: terrain_survey
description: >
  A 1 km survey north at 2 m/s, 10 m above the seabed, over a 15 % slope (the seabed rising 30 m
  between 150 m and 350 m along the track) and a 10 m ridge (its crest across the track at 700 m,
  Gaussian with a 30 m sigma: 20 % on its flanks), the seabed rough to 0.3 m RMS. Flown on the
  estimate: the DVL's four beams give the altitude, the altitude mode the depth setpoint, with the
  slope as feed-forward. A true altitude under 0.5 m is the hull on the seabed: the vehicle is lost.
duration_s: 520
controllers: [mpc, gs]
initial: {depth_m: 60.0, speed_mps: 2.0, heading_rad: 0.0}
navigation: estimated
sensors: {water_depth_m: 70.0, initial_position_sigma_m: 1.0}
terrain:
  seabed:
    mean_depth_m: 70.0
    slope_pct: -15.0
    slope_from_m: 150.0
    slope_to_m: 350.0
    ridges: [{height_m: 10.0, width_m: 30.0, north_m: 700.0}]
    roughness_rms_m: 0.3
    seed: 1
  altitude_m: 10.0
  min_altitude_m: 4.0
  slope_feedforward: true
  lead_s: 2.0
guidance:
  path: none
  heading_rad: 0.0
  depth_profile: constant
  depth_m: 60.0
  speed_mps: 2.0
mpc: {preset: tuned}
