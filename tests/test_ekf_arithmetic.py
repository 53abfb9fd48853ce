"""The navigation filter's arithmetic (infante_nav.compiled_ekf), held to different methods.

The arithmetic is written once and flown compiled; here it meets what other methods give: the
transition matrix the finite-difference Jacobian of the state update, the state update the
strapdown equations evaluated with scipy's rotations and numpy's cross product, the process noise
its terms written out from the figures, and a correction the Kalman update in its standard form
(K by a linear solve, P - K S K'). The filter is judged against the truth elsewhere
(test_navigation: NEES, drift, gates).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from infante_nav import compiled_ekf
from infante_nav.ekf import GYRO_BIAS_WALK_FLOOR, FilterNoise, NavigationFilter
from scipy.spatial.transform import Rotation

from infante_sim.sensors import load_sensor_parameters

NOISE = FilterNoise.from_sensor_parameters(load_sensor_parameters())
Q = compiled_ekf.process_noise_vector(NOISE, GYRO_BIAS_WALK_FLOOR)


def _dispersed(rng):
    """A state, an IMU reading (rates, specific force), roll and pitch, and an interval."""
    x = np.concatenate([rng.normal(0, 50, 3), rng.normal([1.5, 0, 0], 0.5), [rng.uniform(-2.8, 2.8)],
                        rng.normal(0, 1e-2, 3), rng.normal(0, 1e-4, 1), rng.normal(0, 1e-2, 1)])
    rate, force = rng.normal(0, 0.3, 3), rng.normal([0, 0, -9.81], 1.0)
    return x, rate, force, rng.normal(0, 0.3), rng.uniform(-1.2, 1.2), float(rng.choice([0.01, 0.02, 0.1]))


def test_the_state_update_is_the_strapdown_model_evaluated_with_scipy_rotations():
    rng = np.random.default_rng(1)
    for _ in range(300):
        x, rate, force, phi, theta, dt = _dispersed(rng)
        x_next, _, corrected = compiled_ekf.transition(x, rate, force, phi, theta, dt, NOISE.gravity)
        R = Rotation.from_euler("ZYX", [x[6], theta, phi]).as_matrix()  # body FRD -> NED
        omega = rate - np.array([0.0, 0.0, x[10]])
        v = x[3:6]
        gravity_body = R.T @ np.array([0.0, 0.0, NOISE.gravity])
        v_dot = force - x[7:10] + gravity_body - np.cross(omega, v)
        psi_dot = (omega[1] * math.sin(phi) + omega[2] * math.cos(phi)) / math.cos(theta)
        np.testing.assert_allclose(x_next[0:3], x[0:3] + R @ v * dt, rtol=0, atol=1e-10)
        np.testing.assert_allclose(x_next[3:6], v + v_dot * dt, rtol=0, atol=1e-12)
        assert x_next[6] == pytest.approx(x[6] + psi_dot * dt, abs=1e-12)
        np.testing.assert_array_equal(x_next[7:], x[7:])  # biases: random walks, constant in the mean
        np.testing.assert_allclose(corrected, omega, rtol=0, atol=0)


def test_the_transition_matrix_is_the_finite_difference_jacobian_of_the_state_update():
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(100):
        x, rate, force, phi, theta, dt = _dispersed(rng)
        _, Phi, _ = compiled_ekf.transition(x, rate, force, phi, theta, dt, NOISE.gravity)
        numeric = np.empty((12, 12))
        for j in range(12):
            h = 1e-6 * max(1.0, abs(x[j]))
            up, down = x.copy(), x.copy()
            up[j] += h
            down[j] -= h
            numeric[:, j] = (compiled_ekf.transition(up, rate, force, phi, theta, dt, NOISE.gravity)[0]
                             - compiled_ekf.transition(down, rate, force, phi, theta, dt, NOISE.gravity)[0]) / (2 * h)
        worst = max(worst, float(np.max(np.abs(Phi - numeric))))
    assert worst < 1e-7, worst


def test_the_process_noise_is_each_figure_over_the_interval():
    """From P = 0 a prediction leaves Q, each term written out from the sensor figures."""
    n, dt, speed = NOISE, 0.01, 2.0
    x = np.zeros(12)
    x[3] = speed
    P = np.zeros((12, 12))
    compiled_ekf.predict(x, P, np.zeros(3), np.array([0.0, 0.0, -n.gravity]), 0.0, 0.0, dt, Q)
    tilt = n.roll_pitch_noise ** 2 / n.imu_rate_hz  # the AHRS's white tilt, per reading [rad^2 s]
    expected = np.zeros(12)
    expected[0:3] = (speed ** 2 * tilt + 1e-8) * dt
    expected[3:6] = (n.accel_noise_density ** 2 + n.gravity ** 2 * tilt) * dt
    expected[6] = (n.gyro_noise_density ** 2 + 1e-12) * dt
    expected[7:10] = (n.accel_bias_random_walk ** 2 + 1e-14) * dt
    expected[10] = max(n.gyro_bias_random_walk, GYRO_BIAS_WALK_FLOOR) ** 2 * dt
    np.testing.assert_allclose(np.diag(P), expected, rtol=1e-12, atol=0)
    assert np.count_nonzero(P - np.diag(np.diag(P))) == 0


def test_the_covariance_prediction_is_phi_p_phi_transpose_plus_q():
    rng = np.random.default_rng(4)
    for _ in range(100):
        x, rate, force, phi, theta, dt = _dispersed(rng)
        A = rng.normal(0.0, 0.05, (12, 12))
        P = A @ A.T + np.diag(rng.uniform(1e-6, 1e-2, 12))
        _, Phi, _ = compiled_ekf.transition(x, rate, force, phi, theta, dt, NOISE.gravity)
        Q_only = np.zeros((12, 12))
        compiled_ekf.predict(x.copy(), Q_only, rate, force, phi, theta, dt, Q)
        expected = Phi @ P @ Phi.T + Q_only
        compiled_ekf.predict(x.copy(), P, rate, force, phi, theta, dt, Q)
        np.testing.assert_allclose(P, expected, rtol=0, atol=1e-14 * np.abs(expected).max())
        np.testing.assert_array_equal(P, P.T)


@pytest.mark.parametrize("rows", [1, 2, 3])
def test_a_correction_is_the_kalman_update_in_its_standard_form(rows):
    rng = np.random.default_rng(10 + rows)
    for _ in range(200):
        A = rng.normal(0.0, 0.1, (12, 12))
        P = A @ A.T + np.diag(rng.uniform(1e-4, 1e-1, 12))
        x = rng.normal(0.0, 1.0, 12)
        x[6] = rng.uniform(-2.5, 2.5)
        H = np.zeros((rows, 12))
        for i, state in enumerate(rng.choice(12, rows, replace=False)):
            H[i, state] = 1.0
        R = np.diag(rng.uniform(1e-3, 1.0, rows))
        innovation = rng.normal(0.0, 0.1, rows)
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T  # P H' S^-1, by a solve
        S_inv, nis = compiled_ekf.innovation_test(P, H, R, innovation)
        assert nis == pytest.approx(float(innovation @ np.linalg.solve(S, innovation)), rel=1e-10)
        x_after, P_after = x.copy(), P.copy()
        compiled_ekf.fuse(x_after, P_after, H, R, S_inv, innovation)
        expected_x = x + K @ innovation
        expected_x[6] = (expected_x[6] + math.pi) % (2 * math.pi) - math.pi
        np.testing.assert_allclose(x_after, expected_x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(P_after, P - K @ S @ K.T, rtol=0, atol=1e-12 * np.abs(P).max())


def test_the_filter_flies_the_compiled_arithmetic():
    """One predict and one correction of the filter move its arrays as the kernels do."""
    f = NavigationFilter(NOISE, (1.0, 2.0, 20.0), (2.0, 0.1, 0.0), 0.3)
    x, P = f.x.copy(), f.P.copy()
    rate, force = np.array([0.01, -0.02, 0.05]), np.array([0.1, 0.0, -9.7])
    f.predict(0.01, rate, force, 0.02, -0.03)
    expected_rate = compiled_ekf.predict(x, P, rate, force, 0.02, -0.03, 0.01, Q)
    np.testing.assert_array_equal(f.x, x)
    np.testing.assert_array_equal(f.P, P)
    np.testing.assert_array_equal(f.rate_body, expected_rate)


def test_the_compiled_wrap_is_the_frames_wrap_bit_for_bit():
    from infante_core.frames import wrap_angle

    values = np.concatenate([np.random.default_rng(1).normal(0, 20, 2000),
                             [0.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 2 * math.pi, 1e-300, -1e-300]])
    for a in values:
        assert compiled_ekf.wrap_angle(a) == wrap_angle(a), a


def test_the_published_covariances_carry_the_filters_terms():
    """The pose covariance is the filter's on position and heading (with their cross terms) and the
    AHRS's on roll and pitch; the twist's yaw rate is the gyro's white noise over a reading plus the
    z-gyro bias's variance (the bias-corrected rate is what is published)."""
    from infante_nav.navigator import Navigator

    sensors = load_sensor_parameters()
    nav = Navigator(NOISE, (sensors.gnss.datum_latitude, sensors.gnss.datum_longitude), (0.0, 0.0, 10.0),
                    (2.0, 0.0, 0.0), 0.2)
    f = nav.filter
    rng = np.random.default_rng(5)
    A = rng.normal(0.0, 0.1, (12, 12))
    f.P = A @ A.T + np.diag(rng.uniform(1e-4, 1e-2, 12))
    pose, twist = nav.pose_twist_covariance()
    idx = [0, 1, 2]
    np.testing.assert_array_equal(pose[np.ix_(idx, idx)], f.P[np.ix_(idx, idx)])
    np.testing.assert_array_equal(pose[0:3, 5], f.P[0:3, 6])
    assert pose[5, 5] == f.P[6, 6] and pose[3, 3] == pose[4, 4] == NOISE.roll_pitch_noise ** 2
    np.testing.assert_array_equal(twist[0:3, 0:3], f.P[3:6, 3:6])
    white = NOISE.gyro_noise_density ** 2 * NOISE.imu_rate_hz
    assert twist[3, 3] == twist[4, 4] == pytest.approx(white, rel=1e-12)
    assert twist[5, 5] == pytest.approx(white + f.P[10, 10], rel=1e-12)
    assert f.P[10, 10] > 0.1 * white  # the bias term is not negligible here: leaving it out shows
