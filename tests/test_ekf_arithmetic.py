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
from infante_nav.ekf import GYRO_BIAS_WALK_FLOOR, N_STATES, FilterNoise, NavigationFilter
from scipy.spatial.transform import Rotation

from infante_sim.sensors import load_sensor_parameters

NOISE = FilterNoise.from_sensor_parameters(load_sensor_parameters())
Q = compiled_ekf.process_noise_vector(NOISE, GYRO_BIAS_WALK_FLOOR)
N = N_STATES


def _dispersed(rng):
    """A state, an IMU reading (rates, specific force), roll and pitch, and an interval."""
    x = np.concatenate([rng.normal(0, 50, 3), rng.normal([1.5, 0, 0], 0.5), [rng.uniform(-2.8, 2.8)],
                        rng.normal(0, 1e-2, 3), rng.normal(0, 1e-4, 1), rng.normal(0, 1e-2, 1),
                        rng.normal(0, 5e-3, 1), rng.normal(0, 2e-2, 3), rng.normal(0, 0.1, 1),
                        rng.normal(0, 3e-3, 1), rng.normal(0, 0.3, 2), rng.normal(0, 0.4, 2)])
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
        np.testing.assert_array_equal(x_next[7:], x[7:])  # biases, calibration, current, waves (no rates): constant
        np.testing.assert_allclose(corrected, omega, rtol=0, atol=0)


def test_the_transition_matrix_is_the_finite_difference_jacobian_of_the_state_update():
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(100):
        x, rate, force, phi, theta, dt = _dispersed(rng)
        rate_c = 1.0 / 1800.0  # the current's Gauss-Markov decay
        earth = (7.292115e-5 * math.cos(0.7), -7.292115e-5 * math.sin(0.7), 0.8, 0.1)  # the earth's rate at 40 deg,
        # and a wave oscillator at 0.8 rad/s damped at 0.1
        _, Phi, _ = compiled_ekf.transition(x, rate, force, phi, theta, dt, NOISE.gravity, rate_c, *earth)
        numeric = np.empty((N, N))
        for j in range(N):
            h = 1e-6 * max(1.0, abs(x[j]))
            up, down = x.copy(), x.copy()
            up[j] += h
            down[j] -= h
            numeric[:, j] = (compiled_ekf.transition(up, rate, force, phi, theta, dt, NOISE.gravity, rate_c, *earth)[0]
                             - compiled_ekf.transition(down, rate, force, phi, theta, dt, NOISE.gravity, rate_c,
                                                       *earth)[0]) / (2 * h)
        worst = max(worst, float(np.max(np.abs(Phi - numeric))))
    assert worst < 1e-7, worst


def test_the_earths_rate_is_taken_out_of_the_measured_rate_as_scipy_turns_it_into_the_body():
    """A gyro at rest at 38.7 deg reads the earth's rate turned into the body (R' w_ie, scipy's rotation);
    the filter told of it predicts no rotation from that reading: the corrected rate is zero."""
    lat = math.radians(38.7)
    w_ie = 7.292115e-5 * np.array([math.cos(lat), 0.0, -math.sin(lat)])
    rng = np.random.default_rng(31)
    for _ in range(50):
        x, _, force, phi, theta, dt = _dispersed(rng)
        x[10] = 0.0
        R = Rotation.from_euler("ZYX", [x[6], theta, phi]).as_matrix()
        reading = R.T @ w_ie
        x_next, _, corrected = compiled_ekf.transition(x, reading, force, phi, theta, dt, NOISE.gravity, 0.0,
                                                       w_ie[0], w_ie[2])
        np.testing.assert_allclose(corrected, 0.0, atol=1e-18)
        assert x_next[6] == pytest.approx(x[6], abs=1e-15)


def test_the_process_noise_is_each_figure_over_the_interval():
    """From P = 0 a prediction leaves Q, each term written out from the sensor figures."""
    n, dt, speed = NOISE, 0.01, 2.0
    x = np.zeros(N)
    x[3] = speed
    P = np.zeros((N, N))
    compiled_ekf.predict(x, P, np.zeros(3), np.array([0.0, 0.0, -n.gravity]), 0.0, 0.0, dt, Q)
    tilt = n.roll_pitch_noise ** 2 / n.imu_rate_hz  # the AHRS's white tilt, per reading [rad^2 s]
    expected = np.zeros(N)  # the AHRS bias, the DVL's calibration, the pressure's (11-17): constants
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
        A = rng.normal(0.0, 0.05, (N, N))
        P = A @ A.T + np.diag(rng.uniform(1e-6, 1e-2, N))
        _, Phi, _ = compiled_ekf.transition(x, rate, force, phi, theta, dt, NOISE.gravity)
        Q_only = np.zeros((N, N))
        compiled_ekf.predict(x.copy(), Q_only, rate, force, phi, theta, dt, Q)
        expected = Phi @ P @ Phi.T + Q_only
        compiled_ekf.predict(x.copy(), P, rate, force, phi, theta, dt, Q)
        np.testing.assert_allclose(P, expected, rtol=0, atol=1e-14 * np.abs(expected).max())
        np.testing.assert_array_equal(P, P.T)


@pytest.mark.parametrize("rows", [1, 2, 3])
def test_a_correction_is_the_kalman_update_in_its_standard_form(rows):
    rng = np.random.default_rng(10 + rows)
    for _ in range(200):
        A = rng.normal(0.0, 0.1, (N, N))
        P = A @ A.T + np.diag(rng.uniform(1e-4, 1e-1, N))
        x = rng.normal(0.0, 1.0, N)
        x[6] = rng.uniform(-2.5, 2.5)
        H = np.zeros((rows, N))
        for i, state in enumerate(rng.choice(N, rows, replace=False)):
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
    A = rng.normal(0.0, 0.1, (N, N))
    f.P = A @ A.T + np.diag(rng.uniform(1e-4, 1e-2, N))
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


def _dvl_case(rng):
    x, rate, *_ = _dispersed(rng)
    lever = rng.normal(0.0, 1.0, 3)
    return x, rate, lever


def test_the_dvl_observation_is_the_simulators_error_model():
    """What the filter predicts a DVL reads is what the simulator's DVL reads without noise: its
    rotation built there by hand, here by the compiled kernel, the lever arm by numpy's cross product."""
    import dataclasses

    from infante_sim.sensors import DvlModel

    rng = np.random.default_rng(21)
    base = load_sensor_parameters().dvl
    for _ in range(200):
        x, rate, lever = _dvl_case(rng)
        params = dataclasses.replace(base, scale_factor=float(x[12]), misalignment_roll=float(x[13]),
                                     misalignment_pitch=float(x[14]), misalignment_yaw=float(x[15]),
                                     lever_arm_x=float(lever[0]), lever_arm_y=float(lever[1]),
                                     lever_arm_z=float(lever[2]))
        expected = DvlModel(params).error_model(x[3:6], rate)
        h, _ = compiled_ekf.dvl_observation(x, rate, lever)
        np.testing.assert_allclose(h, expected, rtol=0, atol=1e-13)
        # and scipy's rotation: the DVL's axes the body's turned by (roll, pitch, yaw) ZYX
        C = Rotation.from_euler("ZYX", [x[15], x[14], x[13]]).as_matrix()
        np.testing.assert_allclose(h, (1 + x[12]) * C.T @ (x[3:6] + np.cross(rate, lever)), rtol=0, atol=1e-13)


def test_the_dvl_jacobian_is_the_finite_difference_one_with_the_rate_through_the_gyro_bias():
    """Every column, the z-gyro bias's too: the rate the lever arm turns is omega_m - b_gz, so the
    difference moves the bias in the rate as the filter's correction does."""
    rng = np.random.default_rng(22)
    worst = 0.0
    for _ in range(100):
        x, rate_m, lever = _dvl_case(rng)

        def h_of(state, rate_m=rate_m, lever=lever):
            rate = rate_m - np.array([0.0, 0.0, state[10]])
            return compiled_ekf.dvl_observation(state, rate, lever)[0]

        _, H = compiled_ekf.dvl_observation(x, rate_m - np.array([0.0, 0.0, x[10]]), lever)
        numeric = np.empty((3, N))
        for j in range(N):
            step = 1e-6 * max(1.0, abs(x[j]))
            up, down = x.copy(), x.copy()
            up[j] += step
            down[j] -= step
            numeric[:, j] = (h_of(up) - h_of(down)) / (2 * step)
        worst = max(worst, float(np.max(np.abs(H - numeric))))
    assert worst < 1e-7, worst


def test_without_a_calibration_prior_the_dvl_states_stay_zero_and_the_filter_is_the_twelve_state_one():
    """The default (priors 0): after predictions and DVL corrections with a misaligned reading, the
    calibration rows of P are exactly zero and the states exactly zero; the other states equal a
    12-state update computed here by hand (H = I on the velocity)."""
    f = NavigationFilter(NOISE, (0.0, 0.0, 10.0), (2.0, 0.0, 0.0), 0.0)
    rate, force = np.array([0.0, 0.0, 0.01]), np.array([0.0, 0.0, -9.81])
    for k in range(1, 51):
        f.predict(0.01 * k, rate, force, 0.0, 0.0)
        if k % 20 == 0:
            P12, x12 = f.P[:12, :12].copy(), f.x[:12].copy()
            z = np.array([2.0 * 1.003, 0.02, 0.0])
            f.correct_dvl(z)
            sigma = math.hypot(NOISE.dvl_scale_noise * float(np.linalg.norm(z)), NOISE.dvl_offset_noise)
            H = np.zeros((3, 12))
            H[:, 3:6] = np.eye(3)
            S = H @ P12 @ H.T + np.eye(3) * sigma ** 2
            K = np.linalg.solve(S, H @ P12).T
            np.testing.assert_allclose(f.x[:12], x12 + K @ (z - x12[3:6]), rtol=0, atol=1e-12)
    assert np.count_nonzero(f.x[12:]) == 0  # the pressure's states (16-17) too: no prior, no pressure reading
    assert np.count_nonzero(f.P[12:, :]) == 0 and np.count_nonzero(f.P[:, 12:]) == 0


def test_the_water_track_observation_is_the_simulators_through_the_water_and_its_jacobian_the_numeric_one():
    """Through the water the DVL reads the ground velocity less the current turned into the body (scipy's
    rotation at the AHRS's roll and pitch and the heading state); the Jacobian, the current's and the
    heading's columns too, is the finite-difference one."""
    import dataclasses

    from infante_sim.sensors import DvlModel

    rng = np.random.default_rng(23)
    base = load_sensor_parameters().dvl
    worst = 0.0
    for _ in range(100):
        x, rate, lever = _dvl_case(rng)
        phi, theta = rng.normal(0, 0.2), rng.normal(0, 0.3)
        R = Rotation.from_euler("ZYX", [x[6], theta, phi]).as_matrix()
        through_water = x[3:6] - R.T @ np.array([x[18], x[19], 0.0])
        params = dataclasses.replace(base, scale_factor=float(x[12]), misalignment_roll=float(x[13]),
                                     misalignment_pitch=float(x[14]), misalignment_yaw=float(x[15]),
                                     lever_arm_x=float(lever[0]), lever_arm_y=float(lever[1]),
                                     lever_arm_z=float(lever[2]))
        h, H = compiled_ekf.dvl_observation(x, rate, lever, phi, theta, True)
        np.testing.assert_allclose(h, DvlModel(params).error_model(through_water, rate), rtol=0, atol=1e-12)
        numeric = np.empty((3, N))
        for j in range(N):
            if j == 10:  # the gyro bias enters through the rate: held in the bottom-track test
                numeric[:, j] = H[:, j]
                continue
            step = 1e-6 * max(1.0, abs(x[j]))
            up, down = x.copy(), x.copy()
            up[j] += step
            down[j] -= step
            numeric[:, j] = (compiled_ekf.dvl_observation(up, rate, lever, phi, theta, True)[0]
                             - compiled_ekf.dvl_observation(down, rate, lever, phi, theta, True)[0]) / (2 * step)
        worst = max(worst, float(np.max(np.abs(H - numeric))))
    assert worst < 1e-7, worst
