"""infante_ros: what every INFANTE node shares.

:mod:`.topics` (names, types, offered QoS; pure), :mod:`.conversions` (samples <-> messages,
``*_to_ros`` / ``*_from_ros`` pairs), :mod:`.qos`, :mod:`.parameters` (descriptors, one range
per quantity), :mod:`.spin` (main loop), :mod:`.discovery`. The ROS-free types and maths the
cores share (errors, samples, frames, stamps, ranges) are in :mod:`infante_core`.
"""
