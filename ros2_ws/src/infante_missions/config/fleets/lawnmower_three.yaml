name: lawnmower_three
description: >
  Three INFANTEs sweep a lawnmower survey together: each flies its own lawnmower (four 300 m legs,
  corners rounded with 50 m arcs), the same shape 50 m east of its neighbour's, so the fleet's
  legs are 50 m apart; they start 30 m apart along-track and close up by a consensus on their
  virtual targets' path parameters (the Lyapunov follower's), over an acoustic channel: one
  message per vehicle per 4 s TDMA frame, 2 s delay, 30 % of the messages lost.
duration_s: 600
controller: gs
depth_m: 15.0
speed_mps: 2.0
formation: {kind: parallel_lawnmower, vehicles: 3, spacing_m: 50.0, along_spread_m: 30.0, leg_length_m: 300.0,
            legs: 4, fillet_radius_m: 50.0}
graph: line
coordination: {gain_per_s: 0.05, max_correction_mps: 0.3, event_triggered: false}
channel: {frame_s: 4.0, delay_s: 2.0, loss: 0.3, seed: 1}
