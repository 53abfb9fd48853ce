name: seed_mpc_pulse
description: >
  The seed's MPC case (Figs. 8-11): depth setpoint pulse of 8 m at t = 10 s, period 100 s,
  at 2 m/s, heading held north. Compare the 'tuned' and 'seed' MPC presets on it.
duration_s: 110
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
guidance:
  path: none
  heading_rad: 0.0
  depth_profile: pulse
  depth_m: 10.0
  pulse_amplitude_m: 8.0
  pulse_period_s: 100.0
  depth_start_s: 10.0
  speed_mps: 2.0
mpc: {preset: tuned}
