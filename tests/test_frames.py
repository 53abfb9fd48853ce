"""NED/FRD <-> ENU/FLU: round trips and physical meaning, and the odometry conversion."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from infante_core.frames import (
    enu_to_ned,
    euler_enu_to_ned,
    euler_from_quaternion,
    euler_ned_to_enu,
    flu_to_frd,
    frd_to_flu,
    ned_to_enu,
    quaternion_from_euler,
)

from infante_ros.conversions import OdometryError, odometry_from_ros, odometry_to_ros
from infante_sim.simulator import Measurement

angles = st.floats(-math.pi + 1e-3, math.pi - 1e-3)
pitches = st.floats(-1.5, 1.5)
values = st.floats(-1e3, 1e3)


def _rot(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


@settings(max_examples=300, deadline=None)
@given(angles, pitches, angles)
def test_euler_conversion_is_the_same_rotation_as_the_frame_change(phi, theta, psi):
    """R_enu_flu must equal T_enu_ned R_ned_frd T_frd_flu."""
    t_world = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
    t_body = np.diag([1, -1, -1])
    expected = t_world @ _rot(phi, theta, psi) @ t_body
    np.testing.assert_allclose(_rot(*euler_ned_to_enu(phi, theta, psi)), expected, atol=1e-9)
    back = euler_enu_to_ned(*euler_ned_to_enu(phi, theta, psi))
    np.testing.assert_allclose(_rot(*back), _rot(phi, theta, psi), atol=1e-9)


@settings(max_examples=300, deadline=None)
@given(angles, pitches, angles)
def test_quaternion_round_trip(roll, pitch, yaw):
    q = quaternion_from_euler(roll, pitch, yaw)
    assert sum(c * c for c in q) == pytest.approx(1.0)
    np.testing.assert_allclose(_rot(*euler_from_quaternion(*q)), _rot(roll, pitch, yaw), atol=1e-7)


def test_vectors_map_as_rep103_says():
    assert ned_to_enu((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)  # 3 m deep is z = -3 up
    assert enu_to_ned(ned_to_enu((1.0, 2.0, 3.0))) == (1.0, 2.0, 3.0)
    assert frd_to_flu((1.0, 2.0, 3.0)) == (1.0, -2.0, -3.0)
    assert flu_to_frd(frd_to_flu((1.0, 2.0, 3.0))) == (1.0, 2.0, 3.0)
    # heading north (psi = 0) is ENU yaw pi/2; nose-up pitch is negative NED theta... positive ENU pitch
    assert euler_ned_to_enu(0.0, 0.1, 0.0) == pytest.approx((0.0, -0.1, math.pi / 2))


@settings(max_examples=200, deadline=None)
@given(st.tuples(values, values, st.floats(0, 500)), st.tuples(angles, pitches, angles),
       st.tuples(*[st.floats(-5, 5)] * 6))
def test_odometry_round_trip(position, euler, nu):
    meas = Measurement(time=12.34, position_ned=position, euler=euler, nu_ground=nu, depth=position[2],
                       depth_variance=0.0, actuators=(0, 0, 0, 0))
    state = odometry_from_ros(odometry_to_ros(meas.odometry()))
    assert state.time == pytest.approx(12.34, abs=1e-9)
    np.testing.assert_allclose([state.x, state.y, state.z], position, atol=1e-9)
    np.testing.assert_allclose(_rot(state.phi, state.theta, state.psi), _rot(*euler), atol=1e-7)
    np.testing.assert_allclose([getattr(state, k) for k in "uvwpqr"], nu, atol=1e-12)


def test_non_finite_odometry_is_refused_naming_the_field():
    meas = Measurement(0.0, (0, 0, 1), (0, 0, 0), (2, 0, 0, 0, 0, 0), 1.0, 0.0, (0, 0, 0, 0))
    msg = odometry_to_ros(meas.odometry())
    msg.twist.twist.linear.x = math.inf
    with pytest.raises(OdometryError, match="twist.linear.x"):
        odometry_from_ros(msg)
    msg = odometry_to_ros(meas.odometry())
    msg.pose.pose.orientation.x = msg.pose.pose.orientation.y = 0.0
    msg.pose.pose.orientation.z = msg.pose.pose.orientation.w = 0.0
    with pytest.raises(OdometryError, match="orientation"):
        odometry_from_ros(msg)


def test_water_velocity_round_trip_and_frames():
    """The speed log's FRD velocity goes out FLU in base_link (REP 103) and comes back exactly."""
    from infante_core.samples import WaterVelocitySample

    from infante_ros.conversions import water_velocity_from_ros, water_velocity_to_ros

    sample = WaterVelocitySample(12.34, 1.9, 0.1, -0.05)
    msg = water_velocity_to_ros(sample)
    assert msg.header.frame_id == "base_link"
    assert (msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z) == (1.9, -0.1, 0.05)
    back = water_velocity_from_ros(msg)
    assert back == sample


def test_static_transforms_are_the_marine_frames():
    """odom -> odom_ned: the child's x (north) is ENU y, its z (down) is -z; base_link -> base_link_frd:
    the child's y (starboard) is -y, its z (down) is -z (REP-156 draft)."""
    from scipy.spatial.transform import Rotation

    from infante_ros.conversions import static_transforms

    for t in static_transforms(0.0).transforms:
        r = t.transform.rotation
        rot = Rotation.from_quat([r.x, r.y, r.z, r.w])
        if t.child_frame_id == "odom_ned":
            np.testing.assert_allclose(rot.apply([[1, 0, 0], [0, 0, 1]]), [[0, 1, 0], [0, 0, -1]], atol=1e-12)
        else:
            assert t.child_frame_id == "base_link_frd"
            np.testing.assert_allclose(rot.apply([[0, 1, 0], [0, 0, 1]]), [[0, -1, 0], [0, 0, -1]], atol=1e-12)
