# A fleet member's coordination parameter, as its modem sends it (cooperative path following).
std_msgs/Header header        # stamp: the sim time it was sent (the gamma's time); frame_id: "map"
uint8 vehicle                 # the sender's index in the fleet (0-based; namespace /infante_<vehicle+1>)
float64 gamma_m               # its progress along its path less its place, per metre of the formation's reference [m]
float64 arrival_s             # the sim time the acoustic channel delivered it [s] (0 as sent)
