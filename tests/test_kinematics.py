"""The kinematics, eqs. (1)-(3), against rotations built independently of ``model.py`` (scipy).

The position rate must be the body velocity rotated to NED by the ZYX rotation scipy builds,
plus the current; the Euler angle rates must be those of the rotation that the body rates turn,
found by composing scipy rotations and differencing their angles. Every term of the model's
kinematics is non-zero at the state used and large against the tolerance, so a sign error in
any one (the ``cos(phi) r tan(theta)`` of phi_dot, the w term of x_dot, ...) fails.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from infante_sim.model import InfanteModel
from infante_sim.params import load_parameters

P = load_parameters()
STATES = [
    # x, y, z, phi, theta, psi, u, v, w, p, q, r, fins, thrust: every kinematic term non-zero
    [5.0, -3.0, 20.0, 0.07, -0.11, 0.4, 1.9, 0.23, -0.31, 0.05, -0.08, 0.06, 0.12, -0.09, 0.15, 180.0],
    [0.0, 0.0, 50.0, -0.3, 0.25, -2.2, 1.2, -0.4, 0.5, -0.1, 0.12, -0.2, 0.0, 0.0, 0.0, 100.0],
]
CURRENT = [0.13, -0.21, 0.04]


def rotation(phi: float, theta: float, psi: float) -> Rotation:
    """Body FRD -> NED for ZYX Euler angles (yaw, then pitch, then roll about the moved axes)."""
    return Rotation.from_euler("ZYX", [psi, theta, phi])


@pytest.mark.parametrize("state", STATES)
def test_the_position_rate_is_the_body_velocity_in_ned_plus_the_current(state):
    d = InfanteModel(P).derivatives(state, [0.0, 0.0, 0.0, 0.0], CURRENT)
    R = rotation(*state[3:6]).as_matrix()
    expected = R @ np.array(state[6:9]) + np.array(CURRENT)
    np.testing.assert_allclose(d[0:3], expected, rtol=0, atol=1e-12)
    # each velocity component's contribution to each axis is far above the tolerance
    assert np.min(np.abs(R * np.array(state[6:9]))) > 1e-3


@pytest.mark.parametrize("state", STATES)
def test_the_euler_rates_are_those_of_the_rotation_the_body_rates_turn(state):
    phi, theta, psi = state[3:6]
    omega = np.array(state[9:12])  # body rates p, q, r (FRD)
    h = 1e-5
    ahead = rotation(phi, theta, psi) * Rotation.from_rotvec(omega * h)  # body rates: turn about body axes
    behind = rotation(phi, theta, psi) * Rotation.from_rotvec(-omega * h)
    yaw_a, pitch_a, roll_a = ahead.as_euler("ZYX")
    yaw_b, pitch_b, roll_b = behind.as_euler("ZYX")
    expected = np.array([roll_a - roll_b, pitch_a - pitch_b, np.angle(np.exp(1j * (yaw_a - yaw_b)))]) / (2 * h)
    d = InfanteModel(P).derivatives(state, [0.0, 0.0, 0.0, 0.0], CURRENT)
    np.testing.assert_allclose(d[3:6], expected, rtol=0, atol=1e-8)
    sphi, cphi, tth = np.sin(phi), np.cos(phi), np.tan(theta)
    q, r = omega[1], omega[2]
    # the smallest term (sin(phi) q tan(theta), cos(phi) r tan(theta), ...) against the tolerance
    assert min(abs(sphi * q * tth), abs(cphi * r * tth), abs(sphi * r), abs(sphi * q / np.cos(theta))) > 1e-4
