"""infante_ros: what every INFANTE node shares.

:mod:`.topics` (names, types, offered QoS; pure), :mod:`.conversions` (samples <-> messages,
``*_to_ros`` / ``*_from_ros`` pairs; :mod:`.cdr_templates`, :mod:`.instant_messages` and
:mod:`.control_messages` write them pre-serialized, :mod:`.cdr_inputs` reads the sensors'
bytes), :mod:`.qos`, :mod:`.parameters` (descriptors, one range per quantity), :mod:`.spin`
(main loop), :mod:`.discovery`. The ROS-free types and maths the cores share (errors, samples,
frames, stamps, ranges) are in :mod:`infante_core`.
"""
