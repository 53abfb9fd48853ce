"""The stack's topics: names, types and offered QoS, in one place (plain data, no rclpy).

Nodes build their rclpy QoS profiles from these specs (:func:`infante_ros.qos.qos_from_spec`),
and the recorder subscribes to all of them up front, so that a lockstep run loses nothing
to discovery delays. QoS choices:

- ``/clock``: best effort, depth 1, as rclpy's time source subscribes.
- the data that flows between the stack's nodes (the sensors and the navigation solution, the
  measured fins, the speed log, the setpoint, the command): transient local as well as reliable.
  A reader that the writer has matched may not yet have matched the writer (discovery goes both
  ways, and a process on a loaded machine takes its time); a volatile reader loses what was sent
  in between, and with it a run's first instant, which the simulator holds until it is answered
  (so nodes may start in any order). Transient local hands a reader that matches late the
  writer's history (its newest sample, for the stack's depth-1 readers). A volatile reader (a
  foreign tool's) still matches.
- simulated sensors: reliable (a recorder must lose nothing; a best-effort subscriber
  still matches), keep last 1000. A reliable writer can resend only what its history still
  holds: at depth 20 that was 0.2 s of sim time, 10-15 ms of wall time in a lockstep run at
  15-20 x real time, so a recorder process that dropped a packet while it compressed a chunk
  lost the sample for good (110 odometry messages once, in a process-per-node run on a loaded
  machine). 1000 holds 10 s of sim time (about 0.7 MB of odometry).
- commands, setpoints, status: reliable, small depth.
- the path: reliable, transient local, depth 1 (late-joining viewers get it).
- ``/tf``: reliable, depth 1000 (tf2's broadcaster has 100; 1000 for the same reason as the
  sensors); ``/tf_static``: transient local, depth 1.
- viewers' topics: the LOS aim point and the MPC's predicted path, reliable, small depth; the
  vehicle's marker transient local, depth 1 (a late viewer gets the hull).
"""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class TopicSpec:
    """A stack topic: name, type (``pkg/msg/Type``) and offered QoS (reliability, durability, depth)."""

    name: str
    msgtype: str  # "pkg/msg/Type"
    reliability: str = "reliable"  # "reliable" | "best_effort"
    durability: str = "volatile"  # "volatile" | "transient_local"
    depth: int = 10

    @property
    def latched(self) -> bool:
        """A configuration topic whose last message a late viewer needs (the path, /tf_static, the hull)."""
        return self.durability == "transient_local" and self.depth == 1


CLOCK = TopicSpec("/clock", "rosgraph_msgs/msg/Clock", reliability="best_effort", depth=1)
_HANDED = "transient_local"  # (see the module docstring: what flows between the stack's nodes)
ODOMETRY = TopicSpec("/infante/odometry", "nav_msgs/msg/Odometry", durability=_HANDED, depth=1000)
DEPTH = TopicSpec("/infante/depth", "infante_msgs/msg/DepthStamped", durability=_HANDED, depth=1000)
WATER_VELOCITY = TopicSpec("/infante/water_velocity", "geometry_msgs/msg/TwistStamped", durability=_HANDED,
                           depth=1000)
ACTUATOR_STATE = TopicSpec("/infante/actuator_state", "infante_msgs/msg/ActuatorCommand", durability=_HANDED,
                           depth=1000)
ACTUATOR_COMMAND = TopicSpec("/infante/actuator_command", "infante_msgs/msg/ActuatorCommand", durability=_HANDED,
                             depth=10)
SETPOINT = TopicSpec("/infante/setpoint", "infante_msgs/msg/GuidanceSetpoint", durability=_HANDED, depth=10)
PATH = TopicSpec("/infante/path", "nav_msgs/msg/Path", durability="transient_local", depth=1)
TF = TopicSpec("/tf", "tf2_msgs/msg/TFMessage", depth=1000)
TF_STATIC = TopicSpec("/tf_static", "tf2_msgs/msg/TFMessage", durability="transient_local", depth=1)
LOS_TARGET = TopicSpec("/infante/los_target", "visualization_msgs/msg/Marker", depth=10)
MPC_PREDICTION = TopicSpec("/infante/mpc_prediction", "nav_msgs/msg/Path", depth=5)
VEHICLE_MARKER = TopicSpec("/infante/vehicle_marker", "visualization_msgs/msg/Marker", durability="transient_local",
                           depth=1)
# navigation (issue 25): the simulator's sensors and the truth with the estimator's output on ODOMETRY / DEPTH / TF
IMU = TopicSpec("/infante/imu", "sensor_msgs/msg/Imu", durability=_HANDED, depth=1000)
DVL = TopicSpec("/infante/dvl", "geometry_msgs/msg/TwistWithCovarianceStamped", durability=_HANDED, depth=1000)
#: the DVL's water track (issue 45), published when the unit gives one (sensors.dvl.water_track_*_noise)
DVL_WATER = TopicSpec("/infante/dvl_water", "geometry_msgs/msg/TwistWithCovarianceStamped", durability=_HANDED,
                      depth=1000)
PRESSURE = TopicSpec("/infante/pressure", "sensor_msgs/msg/FluidPressure", durability=_HANDED, depth=1000)
GNSS = TopicSpec("/infante/gnss", "sensor_msgs/msg/NavSatFix", durability=_HANDED, depth=1000)
GROUND_TRUTH = TopicSpec("/infante/ground_truth/odometry", "nav_msgs/msg/Odometry", durability=_HANDED, depth=1000)
CONTROLLER_STATUS = TopicSpec("/infante/controller_status", "infante_msgs/msg/ControllerStatus", depth=10)
# a fleet's coordination (issue 43): what a vehicle's modem sends, what the channel delivers to it, and the
# speed the consensus asks of its guidance
COORDINATION_OUT = TopicSpec("/infante/coordination/out", "infante_msgs/msg/CoordinationState", depth=100)
COORDINATION_IN = TopicSpec("/infante/coordination/in", "infante_msgs/msg/CoordinationState", depth=100)
FORMATION_SPEED = TopicSpec("/infante/formation_speed", "infante_msgs/msg/FormationSpeed", durability=_HANDED,
                            depth=10)

STACK_TOPICS = (CLOCK, ODOMETRY, DEPTH, WATER_VELOCITY, ACTUATOR_STATE, ACTUATOR_COMMAND, SETPOINT, PATH,
                COORDINATION_OUT, COORDINATION_IN, FORMATION_SPEED,
                CONTROLLER_STATUS, TF, TF_STATIC, LOS_TARGET, MPC_PREDICTION, VEHICLE_MARKER, IMU, DVL, DVL_WATER,
                PRESSURE, GNSS, GROUND_TRUTH)
BY_NAME = {spec.name: spec for spec in STACK_TOPICS}
#: The topics only a run flown on the estimate has (the simulator publishes them with navigation:=estimated).
NAVIGATION_TOPICS = tuple(spec.name for spec in (IMU, DVL, PRESSURE, GNSS, GROUND_TRUTH))


#: The topics every vehicle of a fleet shares: one clock, one /tf tree (frames prefixed per vehicle).
SHARED_TOPICS = frozenset({CLOCK.name, TF.name, TF_STATIC.name})
#: The default vehicle's prefix: a node in the root namespace (or in /infante) publishes /infante/...
DEFAULT_VEHICLE_PREFIX = "/infante"
_VEHICLE_NAMESPACE = re.compile(r"^(/[A-Za-z][A-Za-z0-9_]*)+$")


def vehicle_of(node_namespace: str) -> str:
    """The vehicle a node in ``node_namespace`` belongs to: '' for the default one, else its namespace.

    A node in the root namespace ``/`` (or in ``/infante``) is the default vehicle's, and its topics
    are the ``/infante/...`` ones; a node started in ``/infante_1`` (``--ros-args -r __ns:=/infante_1``)
    is vehicle ``/infante_1``'s, and publishes and subscribes ``/infante_1/...``.

    >>> vehicle_of("/"), vehicle_of("/infante"), vehicle_of("/infante_2")
    ('', '', '/infante_2')
    """
    if node_namespace in ("", "/", DEFAULT_VEHICLE_PREFIX):
        return ""
    if not _VEHICLE_NAMESPACE.match(node_namespace):
        raise ValueError(f"namespace {node_namespace!r} is not a vehicle namespace (like /infante_1)")
    return node_namespace


def resolve(name: str, vehicle: str) -> str:
    """A stack topic's name for ``vehicle`` (:func:`vehicle_of`): ``/infante/x`` becomes ``<vehicle>/x``.

    The shared topics (/clock, /tf, /tf_static) and every name of the default vehicle are unchanged.

    >>> resolve("/infante/odometry", "/infante_1"), resolve("/tf", "/infante_1"), resolve("/infante/odometry", "")
    ('/infante_1/odometry', '/tf', '/infante/odometry')
    """
    if not vehicle or name in SHARED_TOPICS:
        return name
    if not name.startswith(DEFAULT_VEHICLE_PREFIX + "/"):
        raise ValueError(f"topic {name!r} is not a stack topic of a vehicle")
    return vehicle + name[len(DEFAULT_VEHICLE_PREFIX):]


def vehicle_frame(frame: str, vehicle: str) -> str:
    """A frame of ``vehicle``: ``base_link`` becomes ``infante_1/base_link`` (tf2's prefix); ``map`` is shared.

    >>> vehicle_frame("base_link", "/infante_1"), vehicle_frame("map", "/infante_1"), vehicle_frame("odom", "")
    ('infante_1/base_link', 'map', 'odom')
    """
    if not vehicle or frame in ("", "map") or frame.startswith(vehicle.lstrip("/") + "/"):
        return frame
    return f"{vehicle.lstrip('/')}/{frame}"
