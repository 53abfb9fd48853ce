"""Core types <-> ROS messages for the simulator and the controllers. Nothing else.

Frames: the core is NED/FRD; nav_msgs/Odometry is REP 103/105: pose of "base_link" (FLU)
in "odom" (ENU), twist in "base_link". All frame arithmetic is in :mod:`infante_sim.frames`.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time as TimeMsg
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from infante_msgs.msg import ActuatorCommand, DepthStamped

from .frames import (
    enu_to_ned,
    euler_enu_to_ned,
    euler_from_quaternion,
    euler_ned_to_enu,
    flu_to_frd,
    frd_to_flu,
    ned_to_enu,
    quaternion_from_euler,
)
from .simulator import Measurement
from .topics import TopicSpec

WORLD_FRAME = "odom"
BODY_FRAME = "base_link"


def time_to_ros(seconds: float) -> TimeMsg:
    """Sim time [s] -> builtin_interfaces/Time (rounded to the nanosecond)."""
    total = round(seconds * 1e9)
    return TimeMsg(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)


def time_from_ros(stamp: TimeMsg) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def measurement_to_odometry(meas: Measurement) -> Odometry:
    msg = Odometry()
    msg.header.stamp = time_to_ros(meas.time)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = BODY_FRAME
    e, n, u = ned_to_enu(meas.position_ned)
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = e, n, u
    q = quaternion_from_euler(*euler_ned_to_enu(*meas.euler))
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = q
    lin = frd_to_flu(meas.nu_ground[:3])
    ang = frd_to_flu(meas.nu_ground[3:])
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = lin
    t.angular.x, t.angular.y, t.angular.z = ang
    return msg


class OdometryError(ValueError):
    """An odometry message that cannot be used; the message names the field."""


def odometry_to_state(msg: Odometry) -> dict[str, float]:
    """nav_msgs/Odometry (ENU/FLU) -> core NED/FRD quantities.

    Returns keys x, y, z (NED [m]), phi, theta, psi [rad], u, v, w [m/s], p, q, r [rad/s],
    time [s]. Raises OdometryError naming the first non-finite field.
    """
    p = msg.pose.pose.position
    o = msg.pose.pose.orientation
    lin = msg.twist.twist.linear
    ang = msg.twist.twist.angular
    fields = {"pose.position.x": p.x, "pose.position.y": p.y, "pose.position.z": p.z,
              "pose.orientation.x": o.x, "pose.orientation.y": o.y, "pose.orientation.z": o.z,
              "pose.orientation.w": o.w, "twist.linear.x": lin.x, "twist.linear.y": lin.y,
              "twist.linear.z": lin.z, "twist.angular.x": ang.x, "twist.angular.y": ang.y,
              "twist.angular.z": ang.z}
    for name, value in fields.items():
        if not math.isfinite(value):
            raise OdometryError(f"odometry field '{name}' is not finite: {value!r}")
    try:
        roll, pitch, yaw = euler_from_quaternion(o.x, o.y, o.z, o.w)
    except ValueError as exc:
        raise OdometryError(f"odometry field 'pose.orientation': {exc}") from exc
    phi, theta, psi = euler_enu_to_ned(roll, pitch, yaw)
    x, y, z = enu_to_ned((p.x, p.y, p.z))
    u, v, w = flu_to_frd((lin.x, lin.y, lin.z))
    pr, q, r = flu_to_frd((ang.x, ang.y, ang.z))
    return {"time": time_from_ros(msg.header.stamp), "x": x, "y": y, "z": z, "phi": phi, "theta": theta,
            "psi": psi, "u": u, "v": v, "w": w, "p": pr, "q": q, "r": r}


def depth_to_ros(meas: Measurement) -> DepthStamped:
    msg = DepthStamped()
    msg.header.stamp = time_to_ros(meas.time)
    msg.header.frame_id = BODY_FRAME
    msg.depth_m = float(meas.depth)
    msg.variance_m2 = float(meas.depth_variance)
    return msg


def command_to_ros(time: float, bow: float, stern: float, rudder: float, thrust: float,
                   source: str) -> ActuatorCommand:
    msg = ActuatorCommand()
    msg.header.stamp = time_to_ros(time)
    msg.header.frame_id = BODY_FRAME
    msg.bow_plane_rad, msg.stern_plane_rad, msg.rudder_rad, msg.thrust_n = (
        float(bow), float(stern), float(rudder), float(thrust))
    msg.source = source
    return msg


def command_from_ros(msg: ActuatorCommand) -> tuple[float, float, float, float]:
    return (msg.bow_plane_rad, msg.stern_plane_rad, msg.rudder_rad, msg.thrust_n)


def qos_from_spec(spec: TopicSpec, depth: int | None = None) -> QoSProfile:
    """The rclpy QoS profile of a stack topic (``depth`` overrides the spec's)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth or spec.depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if spec.reliability == "best_effort" else ReliabilityPolicy.RELIABLE,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE))
