# The speed the formation asks of one vehicle's virtual target (the consensus's output), for its guidance.
std_msgs/Header header        # stamp: sim time of the coordination step; frame_id: "map"
float64 speed_mps             # the target's speed along the path [m/s] (the formation's speed, corrected, saturated)
float64 disagreement_m        # its gamma less the neighbours' estimated gammas, averaged [m] (0 with no neighbour)
