# Fin and propeller command for INFANTE, sent by a controller to the simulator (or the vehicle).
# Deflections follow the model's sign convention (body FRD, Fossen): a positive bow or stern
# plane deflection produces upward lift (negative heave force Z in FRD); a positive rudder
# deflection produces a positive sway force Y (starboard) at the stern, i.e. a negative
# (port, counter-clockwise seen from above) yaw moment N.
std_msgs/Header header        # stamp: the sim time the command is meant for; frame_id: "base_link"
float64 bow_plane_rad         # bow plane deflection delta_b [rad]
float64 stern_plane_rad       # stern plane deflection delta_s [rad]
float64 rudder_rad            # rudder deflection delta_r [rad]
float64 thrust_n              # propeller thrust along body x (forward) [N]
string source                 # who sent it, e.g. "mpc", "gs", "open_loop", "safe"
