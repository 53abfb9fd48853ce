# Depth of the vehicle's origin (centre of gravity) below the free surface.
std_msgs/Header header        # stamp: sim time of the measurement; frame_id: "base_link"
float64 depth_m               # depth, positive DOWN [m] (NED z)
float64 variance_m2           # measurement noise variance [m^2]; 0 when noise is off
