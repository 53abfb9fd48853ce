"""The stack's topics: names, types and offered QoS, in one place (plain data, no rclpy).

Nodes build their rclpy QoS profiles from these specs (:func:`infante_ros.qos.qos_from_spec`),
and the recorder subscribes to all of them up front, so that a lockstep run loses nothing
to discovery delays. QoS choices:

- ``/clock``: best effort, depth 1, as rclpy's time source subscribes.
- simulated sensors: reliable (a recorder must lose nothing; a best-effort subscriber
  still matches), keep last 20 (a lockstep burst is one command period of samples).
- commands, setpoints, status: reliable, small depth.
- the path: reliable, transient local, depth 1 (late-joining viewers get it).
- ``/tf``: reliable, depth 100 (as tf2's broadcaster); ``/tf_static``: transient local, depth 1.
- viewers' topics: the LOS aim point and the MPC's predicted path, reliable, small depth; the
  vehicle's marker transient local, depth 1 (a late viewer gets the hull).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TopicSpec:
    """A stack topic: name, type (``pkg/msg/Type``) and offered QoS (reliability, durability, depth)."""

    name: str
    msgtype: str  # "pkg/msg/Type"
    reliability: str = "reliable"  # "reliable" | "best_effort"
    durability: str = "volatile"  # "volatile" | "transient_local"
    depth: int = 10


CLOCK = TopicSpec("/clock", "rosgraph_msgs/msg/Clock", reliability="best_effort", depth=1)
ODOMETRY = TopicSpec("/infante/odometry", "nav_msgs/msg/Odometry", depth=20)
DEPTH = TopicSpec("/infante/depth", "infante_msgs/msg/DepthStamped", depth=20)
WATER_VELOCITY = TopicSpec("/infante/water_velocity", "geometry_msgs/msg/TwistStamped", depth=20)
ACTUATOR_STATE = TopicSpec("/infante/actuator_state", "infante_msgs/msg/ActuatorCommand", depth=20)
ACTUATOR_COMMAND = TopicSpec("/infante/actuator_command", "infante_msgs/msg/ActuatorCommand", depth=10)
SETPOINT = TopicSpec("/infante/setpoint", "infante_msgs/msg/GuidanceSetpoint", depth=10)
PATH = TopicSpec("/infante/path", "nav_msgs/msg/Path", durability="transient_local", depth=1)
TF = TopicSpec("/tf", "tf2_msgs/msg/TFMessage", depth=100)
TF_STATIC = TopicSpec("/tf_static", "tf2_msgs/msg/TFMessage", durability="transient_local", depth=1)
LOS_TARGET = TopicSpec("/infante/los_target", "visualization_msgs/msg/Marker", depth=10)
MPC_PREDICTION = TopicSpec("/infante/mpc_prediction", "nav_msgs/msg/Path", depth=5)
VEHICLE_MARKER = TopicSpec("/infante/vehicle_marker", "visualization_msgs/msg/Marker", durability="transient_local",
                           depth=1)
CONTROLLER_STATUS = TopicSpec("/infante/controller_status", "infante_msgs/msg/ControllerStatus", depth=10)

STACK_TOPICS = (CLOCK, ODOMETRY, DEPTH, WATER_VELOCITY, ACTUATOR_STATE, ACTUATOR_COMMAND, SETPOINT, PATH,
                CONTROLLER_STATUS, TF, TF_STATIC, LOS_TARGET, MPC_PREDICTION, VEHICLE_MARKER)
BY_NAME = {spec.name: spec for spec in STACK_TOPICS}
