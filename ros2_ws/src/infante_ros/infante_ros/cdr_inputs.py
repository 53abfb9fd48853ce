"""The nodes' inputs read from their serialized bytes: odometry, depth, measured fins, speed log, commands.

A typed subscription has rclpy build a Python message of every field before the callback turns
it into a sample: for an Odometry that is its two 36-double covariances too, about 37 us a
message on this machine against 3 us for the 13 numbers a node uses. These readers take the bytes
of a raw subscription (``create_subscription(..., raw=True)``) and unpack only those numbers, at
offsets found by walking the message's strings in the little-endian plain CDR that ROS 2's rmw
layers write (alignment counted from the end of the 4-byte encapsulation header).

Exactly what the typed path gives, for every input: any message outside that layout (big-endian
data, another encapsulation, a string without its terminator, bytes too short for the message)
goes through ``rclpy.serialization.deserialize_message`` and the typed conversion of
:mod:`infante_ros.conversions`, so the fast path is only ever a shortcut to the same sample.
Bytes that do not deserialize at all (a hostile or broken publisher: a typed subscription would
never hand them to a callback) raise :class:`CdrError` ("57 bytes that do not deserialize as
infante_msgs/msg/ActuatorCommand"), which the nodes refuse and count under the input's name.
tests/test_cdr_inputs.py holds each reader to the typed path over random messages and random
corruptions of them.
"""

from __future__ import annotations

import struct

from geometry_msgs.msg import TwistStamped
from infante_core.frames import flu_to_frd
from infante_core.samples import ActuatorSample, DepthSample, OdometrySample, WaterVelocitySample
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from infante_msgs.msg import ActuatorCommand, DepthStamped
from infante_ros.conversions import (
    command_from_ros,
    depth_from_ros,
    odometry_from_fields,
    odometry_from_ros,
    water_velocity_from_ros,
)

#: The encapsulation header of little-endian plain CDR (XCDR1), the layout the fast paths read.
LITTLE_ENDIAN_CDR = b"\x00\x01\x00\x00"
_HEADER_BYTES = 4
_STAMP = struct.Struct("<iI")
_LENGTH = struct.Struct("<I")
_TWO, _THREE, _FOUR, _SIX, _SEVEN = (struct.Struct(f"<{n}d") for n in (2, 3, 4, 6, 7))
#: Odometry after its child_frame_id (8-aligned): position and orientation (7 doubles), the pose's
#: covariance (36), the twist (6), the twist's covariance (36).
_ODOMETRY_TWIST_AT = 7 * 8 + 36 * 8
_ODOMETRY_BYTES = _ODOMETRY_TWIST_AT + 6 * 8 + 36 * 8


class CdrError(ValueError):
    """Bytes on a topic that do not deserialize as its message type."""


def _align(offset: int, size: int) -> int:
    """``offset`` (in the whole buffer) moved up to a multiple of ``size`` counted from the CDR body."""
    body = offset - _HEADER_BYTES
    return _HEADER_BYTES + -(-body // size) * size


def _string_end(data: bytes, at: int) -> int:
    """The offset just after the CDR string whose length field is at ``at`` (4-aligned); -1 off the fast layout.

    Off the fast layout: the length past the data, or no terminating NUL where the length says
    (Fast CDR then keeps every byte: the typed path says). A length of 0 is an empty string to both.
    """
    if at + 4 > len(data):
        return -1
    (length,) = _LENGTH.unpack_from(data, at)
    end = at + 4 + length
    if end > len(data) or data[end - 1] != 0:
        return -1
    return end


def _frame_id_end(data: bytes) -> int:
    """The offset after the frame_id of a ``std_msgs/Header`` that opens the body; -1 off the fast layout."""
    if data[:_HEADER_BYTES] != LITTLE_ENDIAN_CDR:
        return -1
    return _string_end(data, _HEADER_BYTES + 8)  # after the stamp (int32 sec, uint32 nanosec)


def _after_header(data: bytes) -> int:
    """The 8-aligned offset after the header, where the message's doubles begin; -1 off the fast layout."""
    end = _frame_id_end(data)
    return -1 if end < 0 else _align(end, 8)


def _typed(data: bytes, message_type):
    """The typed message of ``data`` (the slow path), or CdrError."""
    try:
        return deserialize_message(data, message_type)
    except Exception as exc:  # rclpy: RMWError (a RuntimeError) from Fast CDR; TypeError for what is not bytes
        name = f"{message_type.__module__.split('.')[0]}/msg/{message_type.__name__}"
        raise CdrError(f"{len(data)} bytes that do not deserialize as {name} ({type(exc).__name__})") from None


def _time(data: bytes) -> float:
    sec, nanosec = _STAMP.unpack_from(data, _HEADER_BYTES)
    return sec + nanosec * 1e-9  # as conversions.time_from_ros


def odometry_from_cdr(data: bytes) -> tuple[OdometrySample, int, int]:
    """``nav_msgs/Odometry`` bytes -> (its NED/FRD sample, as odometry_from_ros, the stamp's sec, nanosec).

    Raises OdometryError as odometry_from_ros does, CdrError for bytes that are no Odometry.
    """
    at = _frame_id_end(data)
    if at >= 0:
        at = _string_end(data, _align(at, 4))  # child_frame_id
    if at >= 0:
        at = _align(at, 8)
    if at >= 0 and at + _ODOMETRY_BYTES <= len(data):
        sec, nanosec = _STAMP.unpack_from(data, _HEADER_BYTES)
        sample = odometry_from_fields(sec + nanosec * 1e-9, *_SEVEN.unpack_from(data, at),
                                      *_SIX.unpack_from(data, at + _ODOMETRY_TWIST_AT))
        return sample, sec, nanosec
    msg = _typed(data, Odometry)
    return odometry_from_ros(msg), msg.header.stamp.sec, msg.header.stamp.nanosec


def depth_from_cdr(data: bytes) -> DepthSample:
    """``infante_msgs/DepthStamped`` bytes -> a depth reading, as depth_from_ros (not validated; CdrError)."""
    at = _after_header(data)
    if at >= 0 and at + 16 <= len(data):
        return DepthSample(_time(data), *_TWO.unpack_from(data, at))
    return depth_from_ros(_typed(data, DepthStamped))


def command_from_cdr(data: bytes) -> ActuatorSample:
    """``infante_msgs/ActuatorCommand`` bytes -> fins and thrust, as command_from_ros (not validated; CdrError).

    The ``source`` string is UTF-8 with invalid bytes replaced, up to its first NUL, as rclpy decodes it
    (a C string: an embedded NUL ends it there too). Log it through :func:`infante_core.errors.printable`.
    """
    at = _after_header(data)
    if at >= 0:
        end = _string_end(data, at + 32)
        if end >= 0:
            text = data[at + 36:end - 1].split(b"\0", 1)[0]
            return ActuatorSample(_time(data), *_FOUR.unpack_from(data, at), text.decode("utf-8", "replace"))
    return command_from_ros(_typed(data, ActuatorCommand))


def water_velocity_from_cdr(data: bytes) -> WaterVelocitySample:
    """``geometry_msgs/TwistStamped`` bytes -> the velocity through the water (FRD), as water_velocity_from_ros.

    Not validated (see the node); CdrError for bytes that are no TwistStamped.
    """
    at = _after_header(data)
    if at >= 0 and at + 48 <= len(data):
        u, v, w = flu_to_frd(_THREE.unpack_from(data, at))  # the linear part (the angular one is not used)
        return WaterVelocitySample(_time(data), u, v, w)
    return water_velocity_from_ros(_typed(data, TwistStamped))
