# What guidance asks of a controller at one instant.
std_msgs/Header header            # stamp: sim time the setpoint applies to; frame_id: "odom" (the world frame of the path and the odometry)
float64 depth_m                   # commanded depth, positive DOWN [m]
float64 pitch_rad                 # commanded pitch (NED/FRD, nose up positive) [rad]; 0 in cruise
float64 heading_rad               # commanded heading, compass convention (NED yaw): 0 = north,
                                  # pi/2 = east, clockwise positive, wrapped to (-pi, pi] [rad]
float64 yaw_rate_ff_rad_s         # yaw-rate feed-forward (NED, clockwise positive) [rad/s]
float64 surge_speed_mps           # commanded forward speed through the water, body x [m/s]
float64 cross_track_error_m       # signed distance to the path, positive = vehicle right of
                                  # the path when facing along it [m]
float64 along_track_m             # arc length travelled along the path [m]
float64 los_target_north_m        # the line-of-sight aim point, lookahead ahead of the vehicle's
float64 los_target_east_m         # projection on the path, NED in odom_ned [m]; NaN without a path
bool commands_rudder_and_thrust   # true: a path follower (guidance_law 'lyapunov') commands the rudder and
                                  # the thrust below, which the controller flies as they are (it keeps the
                                  # bow and stern planes); false: heading_rad and surge_speed_mps are its
float64 rudder_rad                # the path follower's rudder (positive turns right) [rad]; NaN otherwise
float64 thrust_n                  # the path follower's thrust [N]; NaN otherwise
float64 target_s_m                # the virtual target's path parameter, arc length from the path's start [m]
float64 target_speed_mps          # the virtual target's speed along the path [m/s]
float64 along_track_error_m       # the vehicle ahead (+) of the virtual target along its tangent [m]
float64 target_cross_track_m      # the vehicle right (+) of the virtual target's tangent [m]
                                  # (the last four NaN with a line-of-sight law; los_target_* is then the
                                  # virtual target's position)
uint32 path_leg                   # the waypoint leg being flown (from 0; 0 on a circle)
string depth_profile              # the depth profile in use, e.g. "constant", "pulse", "steps"
