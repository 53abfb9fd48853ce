"""infante_ros: what every INFANTE node shares.

Pure modules (no rclpy): :mod:`.frames` (NED/FRD <-> ENU/FLU, the one place), :mod:`.samples`
(typed core samples: odometry, depth, fin command), :mod:`.topics` (names, types, offered QoS).
ROS modules: :mod:`.conversions` (samples <-> messages, ``*_to_ros`` / ``*_from_ros`` pairs),
:mod:`.qos`, :mod:`.parameters` (descriptors, one range per quantity), :mod:`.spin` (main loop).
"""
