"""The navigation filter's arithmetic, written once and compiled with numba (pure core, no rclpy).

:class:`infante_nav.ekf.NavigationFilter` holds the state, the gates and the counts; every sum of
its prediction and correction is here, in the subset of Python numba compiles, and runs compiled
(a 12-state prediction in numpy was some twenty small array operations, about 0.1 ms at 100 Hz;
compiled it is a few microseconds). Why numba: the plant's step is compiled the same way
(:mod:`infante_sim.compiled_model`), so the project has one compiler, one on-disk cache and one
rule. The tests hold these functions to different methods, not to a second copy: the transition
matrix to the finite-difference Jacobian of the state update, the state update to rotations scipy
builds, the process noise and the correction to a dense re-derivation
(``tests/test_ekf_arithmetic.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _wrap(angle):
    """:func:`infante_core.frames.wrap_angle` compiled (numba has no math.fmod; np.fmod is the same exact op)."""
    wrapped = np.fmod(angle + math.pi, 2.0 * math.pi)
    if wrapped <= 0.0:
        wrapped += 2.0 * math.pi
    return wrapped - math.pi


def wrap_angle(angle: float) -> float:
    """The compiled wrap, callable from Python (for its test against the frames module's)."""
    return float(_wrap(float(angle)))


def process_noise_vector(noise, gyro_bias_walk_floor: float) -> np.ndarray:
    """What :func:`predict` needs of a :class:`~infante_nav.ekf.FilterNoise`, as float64[6].

    The tilt terms: roll and pitch are the AHRS's, not states; their white noise (sigma per reading)
    tilts gravity (g sigma) and the velocity's rotation (``|v|`` sigma), with the density sigma^2 / rate.

    (gravity [m/s^2], velocity noise density^2 [(m/s^2)^2/Hz], tilt-to-position factor sigma^2 / rate
    [rad^2 s], heading density^2, accelerometer bias walk^2, gyro bias walk^2 (floored)).
    """
    tilt_density2 = (noise.gravity * noise.roll_pitch_noise) ** 2 / noise.imu_rate_hz
    return np.array([noise.gravity,
                     noise.accel_noise_density ** 2 + tilt_density2,
                     noise.roll_pitch_noise ** 2 / noise.imu_rate_hz,
                     noise.gyro_noise_density ** 2 + 1e-12,
                     noise.accel_bias_random_walk ** 2 + 1e-14,
                     max(noise.gyro_bias_random_walk, gyro_bias_walk_floor) ** 2])


@njit(cache=True, nogil=True)
def transition(x, omega_m, force, phi, theta, dt, gravity):
    """One step of the strapdown model over ``dt`` [s] from ``x`` (12): (the next state, Phi, the corrected rates).

    The model (:mod:`infante_nav.ekf`'s docstring): ``p' = R v``, ``v' = (f - b_a) + g_b - omega x v``,
    ``psi' = (q sin(phi) + r cos(phi)) / cos(theta)``, ``omega = omega_m - (0, 0, b_gz)``, the reading
    held over the interval, ``gravity`` [m/s^2] down in NED; the state by Euler (the IMU's 100 Hz
    makes the second-order terms negligible) and ``Phi = I + F dt`` with F the model's Jacobian at
    ``x`` (the Jacobian of this very update). ``x`` is not written.
    """
    n = 12
    v0, v1, v2 = x[3], x[4], x[5]
    psi = x[6]
    wx, wy, wz = omega_m[0], omega_m[1], omega_m[2] - x[10]
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf
    R[1, 0], R[1, 1], R[1, 2] = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
    R[2, 0], R[2, 1], R[2, 2] = -st, ct * sf, ct * cf
    g = gravity
    gb0, gb1, gb2 = g * -math.sin(theta), g * (math.cos(theta) * math.sin(phi)), g * (math.cos(theta) * math.cos(phi))
    # omega x v
    c0 = wy * v2 - wz * v1
    c1 = wz * v0 - wx * v2
    c2 = wx * v1 - wy * v0
    a0 = force[0] - x[7] + gb0 - c0
    a1 = force[1] - x[8] + gb1 - c1
    a2 = force[2] - x[9] + gb2 - c2
    psi_dot = (wy * sf + wz * cf) / ct
    # Phi = I + F dt (F: the Jacobian at the current estimate)
    Phi = np.zeros((n, n))
    for i in range(n):
        Phi[i, i] = 1.0
    for i in range(3):
        for j in range(3):
            Phi[i, 3 + j] = R[i, j] * dt
    Phi[0, 6] = (-R[1, 0] * v0 + -R[1, 1] * v1 + -R[1, 2] * v2) * dt
    Phi[1, 6] = (R[0, 0] * v0 + R[0, 1] * v1 + R[0, 2] * v2) * dt
    # -skew(omega)
    Phi[3, 4] += wz * dt
    Phi[3, 5] += -wy * dt
    Phi[4, 3] += -wz * dt
    Phi[4, 5] += wx * dt
    Phi[5, 3] += wy * dt
    Phi[5, 4] += -wx * dt
    for i in range(3):
        Phi[3 + i, 7 + i] = -dt
    Phi[3, 10] = -v1 * dt
    Phi[4, 10] = v0 * dt
    Phi[6, 10] = (-cf / ct) * dt
    # the state
    p0 = R[0, 0] * v0 + R[0, 1] * v1 + R[0, 2] * v2
    p1 = R[1, 0] * v0 + R[1, 1] * v1 + R[1, 2] * v2
    p2 = R[2, 0] * v0 + R[2, 1] * v1 + R[2, 2] * v2
    x_next = x.copy()
    x_next[0] = x[0] + p0 * dt
    x_next[1] = x[1] + p1 * dt
    x_next[2] = x[2] + p2 * dt
    x_next[3] = v0 + a0 * dt
    x_next[4] = v1 + a1 * dt
    x_next[5] = v2 + a2 * dt
    x_next[6] = _wrap(psi + psi_dot * dt)
    rate = np.empty(3)
    rate[0], rate[1], rate[2] = wx, wy, wz
    return x_next, Phi, rate


@njit(cache=True, nogil=True)
def add_process_noise(P, v, dt, q):
    """Q over ``dt`` [s] added to ``P`` in place, at the velocity ``v`` (3, body) [m/s].

    ``q`` is :func:`process_noise_vector`'s: the velocity's white noise (accelerometer and the
    AHRS tilt's), the position's (the tilt rotating ``v``), the heading's (the gyro's), the
    accelerometer biases' and the z-gyro bias's random walks; the AHRS bias is a constant.
    """
    speed2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    for i in range(3):
        P[3 + i, 3 + i] += q[1] * dt
        P[i, i] += (speed2 * q[2] + 1e-8) * dt
        P[7 + i, 7 + i] += q[4] * dt
    P[6, 6] += q[3] * dt
    P[10, 10] += q[5] * dt


@njit(cache=True, nogil=True)
def predict(x, P, omega_m, force, phi, theta, dt, q):
    """One prediction over ``dt`` [s], in place on ``x`` (12) and ``P`` (12x12); returns the corrected rates (3).

    :func:`transition` for the state and Phi, then ``P = Phi P Phi' + Q`` (:func:`add_process_noise`,
    at the velocity before the step), symmetrised.
    """
    n = 12
    x_next, Phi, rate = transition(x, omega_m, force, phi, theta, dt, q[0])
    v = x[3:6].copy()
    for i in range(n):
        x[i] = x_next[i]
    M = Phi @ P
    Pn = M @ Phi.T
    add_process_noise(Pn, v, dt, q)
    for i in range(n):
        for j in range(n):
            P[i, j] = 0.5 * (Pn[i, j] + Pn[j, i])
    return rate


@njit(cache=True, nogil=True)
def innovation_test(P, H, R, innovation):
    """(S^-1, NIS) of one measurement: S = H P H' + R, NIS = innovation' S^-1 innovation."""
    S = H @ P @ H.T + R
    S_inv = np.linalg.inv(S)
    nis = 0.0
    m = innovation.shape[0]
    for i in range(m):
        for j in range(m):
            nis += innovation[i] * S_inv[i, j] * innovation[j]
    return S_inv, nis


@njit(cache=True, nogil=True)
def fuse(x, P, H, R, S_inv, innovation):
    """The Kalman correction in place: x += K innovation, P by Joseph's form (K = P H' S^-1)."""
    n = x.shape[0]
    K = P @ H.T @ S_inv
    dx = K @ innovation
    for i in range(n):
        x[i] = x[i] + dx[i]
    x[6] = _wrap(x[6])
    IKH = np.eye(n) - K @ H
    Pn = IKH @ P @ IKH.T + K @ R @ K.T
    for i in range(n):
        for j in range(n):
            P[i, j] = Pn[i, j]
