name: seed_turning_circle
description: >
  The seed's Fig. 7: fixed thrust and fixed rudder (0.2 rad) at 2 m/s and 30 m depth; the
  vehicle settles on a steady turning circle. Open loop: no guidance, no depth control.
duration_s: 300
controllers: [open_loop]
initial: {depth_m: 30.0, speed_mps: 2.0, heading_rad: 0.0}
open_loop: {bow_plane_rad: 0.0, stern_plane_rad: 0.0, rudder_rad: 0.2, thrust_n: 141.6}
