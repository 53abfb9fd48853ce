# INFANTE AUV plant parameters. SI units; dimensional coefficients (the rho/2 L^k scaling
# of the seed's Table 2 is already applied). Body frame FRD with its origin at the centre
# of gravity; world frame NED. Every entry: value, unit, source.
#   seed_table2     : printed in the seed paper's Table 2
#   seed_AB         : derived from the seed's 2 m/s linear model (A, B) and Table 2's added
#                     masses, as in shared/notes/infante-model.md (test_params re-derives them)
#   axisymmetry     : not given; taken from the other plane of an axisymmetric hull
#                     (w,q,Z,M) <-> (v,-r,Y,-N)
#   assumption      : not given; chosen here, see the comment
schema_version: 1
name: INFANTE
parameters:
  # ---------------------------------------------------------------- rigid body
  mass:            {value: 2258.437, unit: kg,      source: seed_AB}
  inertia_y:       {value: 1700.814, unit: kg m^2,  source: seed_AB}
  inertia_x:       {value: 300.0,    unit: kg m^2,  source: assumption}   # ~ m r^2/2, r = 0.5 m
  inertia_z:       {value: 1700.814, unit: kg m^2,  source: axisymmetry}  # = I_y
  gravity:         {value: 9.81,     unit: m/s^2,   source: assumption}
  buoyancy_ratio:  {value: 1.0,      unit: "-",     source: seed_AB}      # B / W; neutral (A[0,3] ~ 0)
  bg_distance:     {value: 0.040390, unit: m,       source: seed_AB}      # CB above CG: M_theta = -BG W = -895.6 N m
  # ---------------------------------------------------------------- surge
  X_udot:          {value: -141.9,   unit: kg,      source: seed_table2}
  X_uu:            {value: -35.4,    unit: kg/m,    source: seed_table2}  # X = X_uu u|u|
  X_wq:            {value: 137.0,    unit: kg,      source: seed_table2}
  X_qq:            {value: 9587.4,   unit: kg m,    source: seed_table2}
  X_rr:            {value: 832.0,    unit: kg m,    source: seed_table2}
  X_vv:            {value: -128.0,   unit: kg/m,    source: seed_table2}
  X_ww:            {value: -89.48,   unit: kg/m,    source: seed_table2}
  X_w_ds:          {value: -221.7,   unit: kg/m,    source: seed_table2}  # X = X_w_ds u w delta_s
  X_q_ds:          {value: -308.9,   unit: kg,      source: seed_table2}  # X = X_q_ds u q delta_s
  X_dsds:          {value: -455.0,   unit: kg/m,    source: seed_table2}  # X = X_dsds u^2 delta_s^2
  X_dbdb:          {value: -455.0,   unit: kg/m,    source: assumption}   # bow planes ~ stern planes (Z_db ~ Z_ds)
  X_drdr:          {value: -80.3,    unit: kg/m,    source: seed_table2}
  # ---------------------------------------------------------------- heave and pitch (vertical plane)
  Z_wdot:          {value: -4617.0,  unit: kg,      source: seed_table2}
  Z_qdot:          {value: -1701.9,  unit: kg m,    source: seed_table2}
  M_wdot:          {value: -2090.4,  unit: kg m,    source: seed_table2}
  M_qdot:          {value: -1692.3,  unit: kg m^2,  source: seed_table2}
  Z_uw:            {value: -3019.004, unit: kg/m,   source: seed_AB}      # Z = Z_uw u w
  Z_uq:            {value: 2628.681, unit: kg,      source: seed_AB}      # Z = Z_uq u q (m u q is separate)
  M_uw:            {value: 2113.063, unit: kg,      source: seed_AB}      # Munk moment, destabilizing
  M_uq:            {value: -6305.756, unit: kg m,   source: seed_AB}
  Z_ww:            {value: -667.5,   unit: kg/m,    source: axisymmetry}  # Z = Z_ww w|w| (from Y_vv)
  M_ww:            {value: -433.8,   unit: kg,      source: axisymmetry}  # M = M_ww w|w| (from -N_vv)
  Z_qq:            {value: 32.5,     unit: kg m,    source: axisymmetry}  # Z = Z_qq q|q| (from -Y_rr)
  M_qq:            {value: -310.0,   unit: kg m^2,  source: axisymmetry}  # M = M_qq q|q| (from N_rr)
  Z_ds:            {value: -689.7,   unit: kg/m,    source: seed_table2}  # Z = Z_ds u^2 delta_s
  M_ds:            {value: -791.3,   unit: kg,      source: seed_table2}
  Z_db:            {value: -694.277, unit: kg/m,    source: seed_AB}      # bow planes 1.34 m ahead of CG
  M_db:            {value: 930.554,  unit: kg,      source: seed_AB}
  # ---------------------------------------------------------------- sway and yaw (horizontal plane)
  Y_vdot:          {value: -1715.4,  unit: kg,      source: seed_table2}
  Y_rdot:          {value: 186.9,    unit: kg m,    source: seed_table2}
  N_vdot:          {value: 957.0,    unit: kg m,    source: seed_table2}
  N_rdot:          {value: -1349.0,  unit: kg m^2,  source: seed_table2}
  Y_vv:            {value: -667.5,   unit: kg/m,    source: seed_table2}  # read as cross-flow Y = Y_vv v|v|
  N_vv:            {value: 433.8,    unit: kg,      source: seed_table2}  # N = N_vv v|v|
  Y_rr:            {value: -32.5,    unit: kg m,    source: seed_table2}  # Y = Y_rr r|r| (L^4 scaling)
  N_rr:            {value: -310.0,   unit: kg m^2,  source: seed_table2}  # N = N_rr r|r| (L^5 scaling)
  Y_uv:            {value: -3019.004, unit: kg/m,   source: axisymmetry}  # = Z_uw; the seed gives no linear sway term
  Y_ur:            {value: -2628.681, unit: kg,     source: axisymmetry}  # = -Z_uq
  N_uv:            {value: -2113.063, unit: kg,     source: axisymmetry}  # = -M_uw
  N_ur:            {value: -6305.756, unit: kg m,   source: axisymmetry}  # = M_uq; the seed gives no N_ur
  Y_dr:            {value: 117.2,    unit: kg/m,    source: seed_table2}  # Y = Y_dr u^2 delta_r
  N_dr:            {value: -266.0,   unit: kg,      source: seed_table2}
  # ---------------------------------------------------------------- roll
  K_pdot:          {value: -40.6,    unit: kg m^2,  source: seed_table2}  # printed as "K_qdot"; read as K_pdot
  K_p:             {value: -250.0,   unit: kg m^2/s, source: assumption}  # linear roll damping, zeta ~ 0.25
  K_pp:            {value: -100.0,   unit: kg m^2,  source: assumption}   # K = K_pp p|p|
  # ---------------------------------------------------------------- actuators (none given by the seed)
  fin_limit:       {value: 0.4363,   unit: rad,     source: assumption}   # +/-25 deg, bow, stern and rudder
  fin_rate_limit:  {value: 0.5236,   unit: rad/s,   source: assumption}   # 30 deg/s
  fin_time_constant: {value: 0.1,    unit: s,       source: assumption}   # first-order servo lag
  thrust_min:      {value: -200.0,   unit: N,       source: assumption}
  thrust_max:      {value: 600.0,    unit: N,       source: assumption}   # top speed ~ 3.9 m/s
  thrust_time_constant: {value: 1.0, unit: s,       source: assumption}
  depth_rating:    {value: 500.0,    unit: m,       source: assumption}
