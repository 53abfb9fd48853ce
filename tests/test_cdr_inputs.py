"""The nodes' CDR readers (infante_ros.cdr_inputs) give what the typed path gives, for every input.

The typed path: ``deserialize_message`` and the conversion of infante_ros.conversions, as a typed
subscription and its callback would. Over random messages (any frame ids and strings, any
doubles, NaN and infinities) and random corruptions of their bytes (truncation, flipped bytes,
a foreign encapsulation, trailing bytes): the same sample or the same error, and CdrError exactly
when the bytes do not deserialize.
"""

from __future__ import annotations

import math
import struct

import pytest
from geometry_msgs.msg import TwistStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from infante_core.samples import ActuatorSample, DepthSample, WaterVelocitySample
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message

from infante_msgs.msg import ActuatorCommand, DepthStamped
from infante_ros import cdr_inputs
from infante_ros.cdr_inputs import (
    CdrError,
    command_from_cdr,
    depth_from_cdr,
    odometry_from_cdr,
    water_velocity_from_cdr,
)
from infante_ros.conversions import (
    OdometryError,
    command_from_ros,
    depth_from_ros,
    odometry_from_ros,
    water_velocity_from_ros,
)

doubles = st.floats(allow_nan=True, allow_infinity=True, width=64)
texts = st.text(max_size=12)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))


def _key(value):
    """Comparable with NaN: the repr of every field (a sample's dataclass repr, an exception's type and text)."""
    return repr(value)


def _outcome(call, *args):
    try:
        return _key(call(*args))
    except (OdometryError, CdrError) as exc:
        return f"{type(exc).__name__}: {exc}"


def _typed_outcome(data: bytes, message_type, convert, with_stamp: bool = False):
    """What a typed subscription's callback would make of ``data``; CdrError where it never deserializes."""
    try:
        msg = deserialize_message(data, message_type)
    except Exception:  # noqa: BLE001 - whatever rclpy raises: the reader must say CdrError then
        return "CdrError"
    try:
        sample = convert(msg)
    except OdometryError as exc:
        return f"OdometryError: {exc}"
    if with_stamp:
        return _key((sample, msg.header.stamp.sec, msg.header.stamp.nanosec))
    return _key(sample)


def _same(data: bytes, reader, message_type, convert, with_stamp: bool = False):
    ours = _outcome(reader, data)
    typed = _typed_outcome(data, message_type, convert, with_stamp)
    if typed == "CdrError":
        assert ours.startswith("CdrError: "), (ours, data)
    else:
        assert ours == typed, data


def _odometry(stamp, frames, values) -> Odometry:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id, msg.child_frame_id = frames
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    (p.x, p.y, p.z, o.x, o.y, o.z, o.w, lin.x, lin.y, lin.z, ang.x, ang.y, ang.z) = values
    msg.pose.covariance = [float(i) for i in range(36)]
    msg.twist.covariance = [-float(i) for i in range(36)]
    return msg


def _corruptions(data: bytes, draw) -> bytes:
    kind = draw(st.sampled_from(["none", "truncate", "flip", "header", "append", "length"]))
    if kind == "truncate":
        return data[:draw(st.integers(0, len(data) - 1))]
    if kind == "flip":
        i = draw(st.integers(0, len(data) - 1))
        return data[:i] + bytes([draw(st.integers(0, 255))]) + data[i + 1:]
    if kind == "header":
        return draw(st.sampled_from([b"\x00\x00\x00\x00", b"\x00\x01\x00\x04", b"\x00\x07\x00\x00"])) + data[4:]
    if kind == "append":
        return data + draw(st.binary(max_size=16))
    if kind == "length":  # the frame_id's length field
        return data[:12] + struct.pack("<I", draw(st.integers(0, 2**32 - 1))) + data[16:]
    return data


@settings(max_examples=400, deadline=None)
@given(stamps, st.tuples(texts, texts), st.lists(doubles, min_size=13, max_size=13), st.data())
def test_odometry_is_the_typed_paths(stamp, frames, values, data):
    raw = _corruptions(serialize_message(_odometry(stamp, frames, values)), data.draw)
    _same(raw, odometry_from_cdr, Odometry, odometry_from_ros, with_stamp=True)


def test_the_stacks_own_messages_take_the_fast_path(monkeypatch):
    """What the simulator and the controllers publish (their pre-serialized bytes) never reaches
    deserialize_message, and reads back to the numbers that went in."""
    from infante_ros.control_messages import command_encoder, command_message
    from infante_ros.instant_messages import encode_instant, encode_water_velocity, instant_templates

    templates = instant_templates(0.04)
    reading = (12.34, 1.0, 2.0, 10.5, 0.01, 0.02, 1.0, 2.0, 0.1, 0.05, 0.001, 0.002, 0.01, 10.6)
    _, odometry, _, depth, actuators = encode_instant(templates, reading, (0.1, -0.05, 0.02, 150.0))
    water = encode_water_velocity(templates, 12.34, 2.0, 0.1, -0.05)
    command = command_message(command_encoder(), 12.4, 0.2, -0.1, 0.05, 120.0, "mpc")
    typed_odometry = odometry_from_ros(deserialize_message(odometry, Odometry))
    monkeypatch.setattr(cdr_inputs, "deserialize_message", None)  # the slow path would fail now
    sample, sec, nanosec = odometry_from_cdr(odometry)
    assert (sec, nanosec) == (12, 340_000_000) and repr(sample) == repr(typed_odometry)
    assert sample.z == 10.5 and sample.u == 2.0
    assert depth_from_cdr(depth) == DepthSample(12.34, 10.6, 0.04)
    assert command_from_cdr(actuators) == ActuatorSample(12.34, 0.1, -0.05, 0.02, 150.0, "sim_actual")
    assert command_from_cdr(command) == ActuatorSample(12.4, 0.2, -0.1, 0.05, 120.0, "mpc")
    assert water_velocity_from_cdr(water) == WaterVelocitySample(12.34, 2.0, 0.1, -0.05)


@settings(max_examples=300, deadline=None)
@given(stamps, texts, doubles, doubles, st.data())
def test_depth_is_the_typed_paths(stamp, frame, depth, variance, data):
    msg = DepthStamped(depth_m=depth, variance_m2=variance)
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    _same(_corruptions(serialize_message(msg), data.draw), depth_from_cdr, DepthStamped, depth_from_ros)


@settings(max_examples=400, deadline=None)
@given(stamps, texts, st.lists(doubles, min_size=4, max_size=4),
       st.one_of(texts, st.sampled_from(["mpc", "gs", "sim_actual", "a\x00b", ""])), st.data())
def test_commands_are_the_typed_paths(stamp, frame, values, source, data):
    msg = ActuatorCommand(bow_plane_rad=values[0], stern_plane_rad=values[1], rudder_rad=values[2],
                          thrust_n=values[3], source=source)
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    _same(_corruptions(serialize_message(msg), data.draw), command_from_cdr, ActuatorCommand, command_from_ros)


def test_strings_off_the_fast_layout_are_the_typed_paths():
    """A string without its NUL (Fast CDR keeps all its bytes), of length 0, in the source and the frame id."""
    raw = serialize_message(ActuatorCommand(source="mpc"))
    no_nul = raw[:-1] + b"x"
    empty = raw[:-8] + struct.pack("<I", 0)
    empty_frame = raw[:12] + struct.pack("<I", 0) + raw[16:]
    for data in (no_nul, empty, empty_frame):
        _same(data, command_from_cdr, ActuatorCommand, command_from_ros)
    assert command_from_cdr(no_nul).source == "mpcx"
    odometry = serialize_message(_odometry((1, 2), ("odom", "base_link"), [0.0] * 6 + [1.0] + [0.0] * 6))
    assert odometry[16:21] == b"odom\x00"
    for data in (odometry[:20] + b"m" + odometry[21:], odometry[:12] + struct.pack("<I", 0) + odometry[16:]):
        _same(data, odometry_from_cdr, Odometry, odometry_from_ros, with_stamp=True)


def test_a_source_that_is_not_utf8_is_replaced_as_rclpy_does():
    raw = bytearray(serialize_message(ActuatorCommand(source="mpc")))
    raw[-3] = 0xFF
    _same(bytes(raw), command_from_cdr, ActuatorCommand, command_from_ros)
    assert command_from_cdr(bytes(raw)).source == "m\ufffdc"


@settings(max_examples=300, deadline=None)
@given(stamps, texts, st.lists(doubles, min_size=6, max_size=6), st.data())
def test_water_velocity_is_the_typed_paths(stamp, frame, values, data):
    msg = TwistStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    t = msg.twist
    t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = values
    _same(_corruptions(serialize_message(msg), data.draw), water_velocity_from_cdr, TwistStamped,
          water_velocity_from_ros)


@pytest.mark.parametrize("reader", [odometry_from_cdr, depth_from_cdr, command_from_cdr, water_velocity_from_cdr])
def test_bytes_that_are_no_message_are_a_cdr_error_naming_the_type(reader):
    for junk in (b"", b"\x00\x01\x00\x00", b"\x00\x01\x00\x00" + b"\xff" * 40):
        with pytest.raises(CdrError, match=r"^\d+ bytes that do not deserialize as \w+/msg/\w+ \(RMWError\)$"):
            reader(junk)


def test_the_stamp_is_the_typed_time():
    msg = DepthStamped(depth_m=1.0)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 599, 990_000_000
    assert depth_from_cdr(serialize_message(msg)).time == 599 + 990_000_000 * 1e-9
    assert math.isclose(depth_from_cdr(serialize_message(msg)).time, 599.99)
