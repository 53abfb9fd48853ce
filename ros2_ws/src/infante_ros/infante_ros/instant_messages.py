"""The simulator's messages of one instant, pre-serialized: /clock, odometry, /tf, depth, actuator state.

The simulator publishes these five at every 0.01 s step. Built as typed messages they cost
more than the physics (rclpy converts and serializes each one on ``publish``); here each is a
:class:`infante_ros.cdr_templates.CdrTemplate` of the message :mod:`infante_ros.conversions`
builds, so its constant parts (frame ids, the depth variance, the source ``sim_actual``) are
the conversions' own, and only the numbers of the instant are packed in. The frames are the
conversions' too (the same :mod:`infante_core.frames` functions): odometry and /tf are the
pose of ``base_link`` (FLU) in ``odom`` (ENU), the twist in ``base_link``.
tests/test_cdr_templates.py holds every message to what the conversions give for the same reading.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from infante_core.frames import euler_ned_to_enu, frd_to_flu, ned_to_enu, quaternion_from_euler
from infante_core.samples import ActuatorSample, DepthSample, OdometrySample, WaterVelocitySample
from rosgraph_msgs.msg import Clock

from infante_ros.cdr_templates import CdrTemplate, stamp_parts
from infante_ros.conversions import (
    command_to_ros,
    depth_to_ros,
    odometry_to_ros,
    transform_from_odometry,
    water_velocity_to_ros,
    with_vehicle_frames,
)

_STAMP = ("header.stamp.sec", "header.stamp.nanosec")
_XYZ = ("x", "y", "z")


def instant_templates(depth_variance_m2: float, vehicle: str = "") -> dict[str, Callable[..., bytes]]:
    """The five encoders of every instant and the speed log's, ``name -> encode(sec, nanosec, *values)``.

    ``clock`` (sec, nanosec); ``odometry`` (stamp, position ENU [m], quaternion x y z w, linear
    [m/s] and angular [rad/s] velocity FLU); ``tf`` (stamp, translation, rotation); ``depth``
    (stamp, depth [m]; the variance ``depth_variance_m2`` [m^2] is fixed); ``actuators`` (stamp,
    bow, stern, rudder [rad], thrust [N]); ``water`` (stamp, velocity through the water FLU [m/s]).
    ``vehicle``: a fleet's vehicle (``/infante_1``): its frames (``infante_1/odom``, ``infante_1/base_link``).
    """
    def framed(msg):
        return with_vehicle_frames(msg, vehicle)

    odometry = framed(odometry_to_ros(OdometrySample(0.0, *([0.0] * 12))))
    tf = "transforms.0."
    return {
        "clock": CdrTemplate(Clock(), ("clock.sec", "clock.nanosec")).encode,
        "odometry": CdrTemplate(odometry, _STAMP + tuple(f"pose.pose.position.{c}" for c in _XYZ)
                                + tuple(f"pose.pose.orientation.{c}" for c in "xyzw")
                                + tuple(f"twist.twist.linear.{c}" for c in _XYZ)
                                + tuple(f"twist.twist.angular.{c}" for c in _XYZ)).encode,
        "tf": CdrTemplate(framed(transform_from_odometry(odometry)),
                          (f"{tf}header.stamp.sec", f"{tf}header.stamp.nanosec")
                          + tuple(f"{tf}transform.translation.{c}" for c in _XYZ)
                          + tuple(f"{tf}transform.rotation.{c}" for c in "xyzw")).encode,
        "depth": CdrTemplate(framed(depth_to_ros(DepthSample(0.0, 0.0, depth_variance_m2))),
                             _STAMP + ("depth_m",)).encode,
        "actuators": CdrTemplate(framed(command_to_ros(ActuatorSample(0.0, 0.0, 0.0, 0.0, 0.0, source="sim_actual"))),
                                 _STAMP + ("bow_plane_rad", "stern_plane_rad", "rudder_rad", "thrust_n")).encode,
        "water": CdrTemplate(framed(water_velocity_to_ros(WaterVelocitySample(0.0, 0.0, 0.0, 0.0))),
                             _STAMP + tuple(f"twist.linear.{c}" for c in _XYZ)).encode,
    }


def _pose(x: float, y: float, z: float, phi: float, theta: float, psi: float) -> tuple[float, ...]:
    """NED position [m] and ZYX Euler angles [rad] -> ENU position and quaternion (x, y, z, w), as odometry_to_ros."""
    return (*ned_to_enu((x, y, z)), *quaternion_from_euler(*euler_ned_to_enu(phi, theta, psi)))


def encode_odometry(encode: dict[str, Callable[..., bytes]], reading: Sequence[float]) -> bytes:
    """The odometry of ``reading`` alone (its first 13 values, as :func:`encode_instant`): the truth's topic."""
    t, x, y, z, phi, theta, psi, u, v, w, p, q, r = reading[:13]
    sec, nanosec = stamp_parts(t)
    return encode["odometry"](sec, nanosec, *_pose(x, y, z, phi, theta, psi), *frd_to_flu((u, v, w)),
                              *frd_to_flu((p, q, r)))


def encode_water_velocity(encode: dict[str, Callable[..., bytes]], t: float, u: float, v: float, w: float) -> bytes:
    """The speed log's TwistStamped at sim time ``t`` [s]: the velocity through the water (FRD) [m/s].

    As :func:`infante_ros.conversions.water_velocity_to_ros` builds it.
    """
    sec, nanosec = stamp_parts(t)
    return encode["water"](sec, nanosec, *frd_to_flu((u, v, w)))


def encode_instant(encode: dict[str, Callable[..., bytes]], reading: Sequence[float],
                   actuators: Sequence[float]) -> tuple[bytes, bytes, bytes, bytes, bytes]:
    """(clock, odometry, tf, depth, actuators) CDR of one instant.

    ``reading``: the simulator's ``measure_flat`` (at least its first 14 values: time [s],
    position NED [m], Euler angles [rad], velocity over ground and angular rate FRD [m/s,
    rad/s], the depth sensor's depth [m]); ``actuators``: the actual bow, stern, rudder [rad]
    and thrust [N].
    """
    t, x, y, z, phi, theta, psi, u, v, w, p, q, r, depth = reading[:14]
    sec, nanosec = stamp_parts(t)
    pose = _pose(x, y, z, phi, theta, psi)
    bow, stern, rudder, thrust = actuators
    return (encode["clock"](sec, nanosec),
            encode["odometry"](sec, nanosec, *pose, *frd_to_flu((u, v, w)), *frd_to_flu((p, q, r))),
            encode["tf"](sec, nanosec, *pose),
            encode["depth"](sec, nanosec, depth),
            encode["actuators"](sec, nanosec, bow, stern, rudder, thrust))
