"""Pre-serialized messages: a CdrTemplate says what rclpy says; the simulator's instant what the conversions say."""

from __future__ import annotations

import struct

import pytest
from geometry_msgs.msg import TwistStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from infante_core.samples import ActuatorSample, WaterVelocitySample
from nav_msgs.msg import Odometry, Path
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker

from infante_msgs.msg import ActuatorCommand, ControllerStatus, DepthStamped, GuidanceSetpoint
from infante_ros.cdr_templates import CdrTemplate, stamp_parts
from infante_ros.control_messages import (
    command_encoder,
    command_message,
    path_encoder,
    path_message,
    setpoint_encoder,
    setpoint_message,
    status_encoder,
    status_message,
    target_encoder,
    target_message,
)
from infante_ros.conversions import (
    command_to_ros,
    depth_to_ros,
    odometry_to_ros,
    path_to_ros,
    setpoint_to_ros,
    status_to_ros,
    target_marker_to_ros,
    time_to_ros,
    transform_from_odometry,
    water_velocity_to_ros,
)
from infante_ros.instant_messages import encode_instant, encode_water_velocity, instant_templates
from infante_sim.simulator import Measurement

finite = st.floats(-1e6, 1e6, allow_nan=False)


def _field_bytes_equal(encoded: bytes, typed: bytes, template: CdrTemplate, formats: str) -> None:
    """Every patched field's bytes are rclpy's (the padding between fields is rclpy's leftover, not compared)."""
    assert len(encoded) == len(typed) == template.size
    for offset, fmt in zip(template.offsets, formats):
        size = struct.calcsize(fmt)
        assert encoded[offset:offset + size] == typed[offset:offset + size]


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 10**9 - 1), st.lists(finite, min_size=6, max_size=6))
def test_template_is_rclpys_message(sec, nanosec, values):
    msg = TwistStamped()
    msg.header.frame_id = "base_link"
    template = CdrTemplate(msg, ("header.stamp.sec", "header.stamp.nanosec", "twist.linear.x", "twist.linear.y",
                                 "twist.linear.z", "twist.angular.x", "twist.angular.y", "twist.angular.z"))
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    lin, ang = msg.twist.linear, msg.twist.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = values
    encoded = template.encode(sec, nanosec, *values)
    assert deserialize_message(encoded, TwistStamped) == msg
    _field_bytes_equal(encoded, serialize_message(msg), template, "iI" + "d" * 6)


def test_template_fields_in_any_order_and_its_refusals():
    msg = DepthStamped()
    msg.header.frame_id = "base_link"
    template = CdrTemplate(msg, ("depth_m", "header.stamp.nanosec", "header.stamp.sec"))
    msg.depth_m, msg.header.stamp.nanosec, msg.header.stamp.sec = 12.5, 7, 3
    assert deserialize_message(template.encode(12.5, 7, 3), DepthStamped) == msg
    with pytest.raises(ValueError, match="2 values for 3 fields"):
        template.encode(1.0, 2)
    with pytest.raises(ValueError, match="'header.frame_id'.*'string'"):
        CdrTemplate(DepthStamped(), ("header.frame_id",))
    with pytest.raises(struct.error):
        template.encode(1.0, -1, 0)  # a negative nanosec does not fit its uint32


def _measurement(values) -> Measurement:
    t = round(abs(values[0]), 3)
    x, y, z, phi, theta, psi, u, v, w, p, q, r, depth = values[1:14]
    return Measurement(time=t, position_ned=(x, y, z), euler=(phi, theta, psi), nu_ground=(u, v, w, p, q, r),
                       depth=depth, depth_variance=0.04, actuators=tuple(values[14:18]))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-50.0, 50.0), min_size=18, max_size=18))
def test_the_simulators_instant_is_what_the_conversions_give(values):
    """The five pre-serialized messages and the speed log's are the conversions' messages of the same reading."""
    meas = _measurement(values)
    reading = (meas.time, *meas.position_ned, *meas.euler, *meas.nu_ground, meas.depth)
    clock, odometry, tf, depth, actuators = encode_instant(instant_templates(0.04), reading, meas.actuators)
    assert deserialize_message(clock, Clock) == Clock(clock=time_to_ros(meas.time))
    typed_odometry = odometry_to_ros(meas.odometry())
    assert deserialize_message(odometry, Odometry) == typed_odometry
    assert deserialize_message(tf, TFMessage) == transform_from_odometry(typed_odometry)
    assert deserialize_message(depth, DepthStamped) == depth_to_ros(meas.depth_sample())
    assert deserialize_message(actuators, ActuatorCommand) == command_to_ros(
        ActuatorSample(meas.time, *meas.actuators, source="sim_actual"))
    water = encode_water_velocity(instant_templates(0.04), meas.time, *values[14:17])
    assert deserialize_message(water, TwistStamped) == water_velocity_to_ros(
        WaterVelocitySample(meas.time, *values[14:17]))


def test_stamp_parts_round_to_the_nanosecond_as_time_to_ros():
    for t in (0.0, 0.01, 0.1 * 3, 123.456789, 599.99, 1e-10, 2.0 ** 30 + 0.5):
        stamp = time_to_ros(t)
        assert stamp_parts(t) == (stamp.sec, stamp.nanosec)
    assert stamp_parts(0.1 * 3) == (0, 300_000_000)  # 0.30000000000000004 s: rounded, not truncated
    assert stamp_parts(0.29999999999) == (0, 300_000_000)


# ---------------------------------------------------------------- the controllers' and guidance's messages
def _typed(cls, data):
    return data if not isinstance(data, bytes) else deserialize_message(data, cls)


@settings(max_examples=100, deadline=None)
@given(st.floats(0.0, 1e5), st.lists(st.floats(-10.0, 1e4), min_size=8, max_size=8), st.integers(0, 2**31),
       st.sampled_from(["mpc", "gs", "safe"]), st.lists(st.booleans(), min_size=3, max_size=3))
def test_commands_and_statuses_are_the_conversions(t, numbers, count, source, saturated):
    commands, statuses = command_encoder(), status_encoder()
    data = command_message(commands, t, *numbers[:4], source)
    assert isinstance(data, bytes)
    assert deserialize_message(data, ActuatorCommand) == command_to_ros(ActuatorSample(t, *numbers[:4], source))
    fields = dict(solve_time_us=numbers[4], iterations=count // 7, scheduled_speed_mps=numbers[5],
                  active_constraints=count % 97, max_slack=numbers[6], rejected_inputs=count, late_steps=count // 3,
                  input_age_s=numbers[7])
    data = status_message(statuses, t, "mpc", "tracking", "solved", "", tuple(saturated), **fields)
    assert isinstance(data, bytes)
    assert deserialize_message(data, ControllerStatus) == status_to_ros(t, "mpc", "tracking", "solved", "",
                                                                         tuple(saturated), **fields)


def test_a_layout_per_string_and_typed_past_the_limit():
    statuses = status_encoder()
    numbers = dict(solve_time_us=1.0, iterations=2, scheduled_speed_mps=2.0, active_constraints=0, max_slack=-1.0,
                   rejected_inputs=0, late_steps=0, input_age_s=0.0)
    out = [status_message(statuses, 1.0, "gs", "safe", "n/a", f"odometry lost for {k} s", (True, False, False),
                          **numbers) for k in range(20)]
    assert all(isinstance(m, bytes) for m in out[:16]) and all(isinstance(m, ControllerStatus) for m in out[16:])
    for k, message in enumerate(out):
        assert _typed(ControllerStatus, message) == status_to_ros(1.0, "gs", "safe", "n/a", f"odometry lost for {k} s",
                                                                  (True, False, False), **numbers)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(0, 10**9 - 1), st.lists(finite, min_size=15, max_size=15),
       st.integers(0, 2**32 - 1), st.sampled_from(["constant", "pulse", "steps"]), st.booleans())
def test_setpoints_and_targets_are_the_conversions(sec, nanosec, numbers, leg, profile, direct):
    names = ("depth_m", "pitch_rad", "heading_rad", "yaw_rate_ff_rad_s", "surge_speed_mps", "cross_track_error_m",
             "along_track_m", "los_target_north_m", "los_target_east_m", "rudder_rad", "thrust_n", "target_s_m",
             "target_speed_mps", "along_track_error_m", "target_cross_track_m")
    fields = dict(zip(names, numbers), path_leg=leg, commands_rudder_and_thrust=direct)
    data = setpoint_message(setpoint_encoder(), sec, nanosec, depth_profile=profile, **fields)
    assert deserialize_message(data, GuidanceSetpoint) == setpoint_to_ros(sec, nanosec, depth_profile=profile, **fields)
    stamp = time_to_ros(0.0)
    stamp.sec, stamp.nanosec = sec, nanosec
    data = target_message(target_encoder(), sec, nanosec, *numbers[:3])
    typed = target_marker_to_ros(stamp, *numbers[:3])  # its float32 colour as rclpy stores it, through CDR
    assert deserialize_message(data, Marker) == deserialize_message(serialize_message(typed), Marker)


@settings(max_examples=50, deadline=None)
@given(st.floats(0.0, 1e5), st.lists(st.tuples(finite, finite, finite), min_size=1, max_size=25))
def test_paths_are_the_conversions(t, points):
    times = [t + 0.1 * k for k in range(len(points))]
    data = path_message(path_encoder(), t, points, times)
    assert deserialize_message(data, Path) == path_to_ros(t, points, times)
