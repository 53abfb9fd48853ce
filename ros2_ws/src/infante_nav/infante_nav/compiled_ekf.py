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
    [rad^2 s], heading density^2, accelerometer bias walk^2, gyro bias walk^2 (floored), the current's
    Gauss-Markov rate 1 / tau [1/s] and its driving density 2 sigma^2 / tau [(m/s)^2/s]; 0 and 0 without
    current states; the earth's rate's north and down components [rad/s] the gyros read, 0 and 0 when
    the filter is told they do not; the wave oscillator's frequency [rad/s] (the filter sets it to the
    encounter frequency at each prediction), damping ratio and head variance [m^2], zeros without it).
    """
    tau = noise.current_time_constant_s
    sigma = noise.current_sigma_mps
    tilt_density2 = (noise.gravity * noise.roll_pitch_noise) ** 2 / noise.imu_rate_hz
    return np.array([noise.gravity,
                     noise.accel_noise_density ** 2 + tilt_density2,
                     noise.roll_pitch_noise ** 2 / noise.imu_rate_hz,
                     noise.gyro_noise_density ** 2 + 1e-12,
                     noise.accel_bias_random_walk ** 2 + 1e-14,
                     max(noise.gyro_bias_random_walk, gyro_bias_walk_floor) ** 2,
                     1.0 / tau if sigma > 0 else 0.0, 2.0 * sigma ** 2 / tau if sigma > 0 else 0.0,
                     noise.earth_rate * math.cos(math.radians(noise.latitude_deg)),
                     -noise.earth_rate * math.sin(math.radians(noise.latitude_deg)),
                     noise.wave_frequency_rad_s, noise.wave_damping, noise.wave_pressure_sigma_m ** 2])


@njit(cache=True, nogil=True)
def transition(x, omega_m, force, phi, theta, dt, gravity, current_rate=0.0, earth_north=0.0, earth_down=0.0,
               wave_frequency=0.0, wave_damping=0.0):
    """One step of the strapdown model over ``dt`` [s] from ``x`` (20): (the next state, Phi, the corrected rates).

    The model (:mod:`infante_nav.ekf`'s docstring): ``p' = R v``, ``v' = (f - b_a) + g_b - omega x v``,
    ``psi' = (q sin(phi) + r cos(phi)) / cos(theta)``, ``omega = omega_m - (0, 0, b_gz)``, the reading
    held over the interval, ``gravity`` [m/s^2] down in NED; the state by Euler (the IMU's 100 Hz
    makes the second-order terms negligible) and ``Phi = I + F dt`` with F the model's Jacobian at
    ``x`` (the Jacobian of this very update). The DVL's and the pressure's calibration states (12-17)
    are constants; the current (18-19) a first-order Gauss-Markov process, its rate ``current_rate``
    [1/s]. The earth's rate, when the filter is told the gyros read it, is taken out of the measured
    rate: ``omega = omega_m - (0, 0, b_gz) - R' w_ie`` with ``w_ie = (earth_north, 0, earth_down)``
    [rad/s] in NED (Omega cos(latitude), -Omega sin(latitude)); the transport rate (v / R_earth, 3e-7
    rad/s at 2 m/s) is left out. The waves' pressure head (states 20-21: the head [m] and its rate)
    is Fossen's linear wave model, ``xi'' + 2 zeta w_e xi' + w_e^2 xi = white``, at the encounter
    frequency ``wave_frequency`` [rad/s] and the damping ratio ``wave_damping``. ``x`` is not written.
    """
    n = x.shape[0]
    v0, v1, v2 = x[3], x[4], x[5]
    psi = x[6]
    wx, wy, wz = omega_m[0], omega_m[1], omega_m[2] - x[10]
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf
    R[1, 0], R[1, 1], R[1, 2] = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
    R[2, 0], R[2, 1], R[2, 2] = -st, ct * sf, ct * cf
    # the earth's rate in the body (R' w_ie) and its derivative in the heading
    e0 = R[0, 0] * earth_north + R[2, 0] * earth_down
    e1 = R[0, 1] * earth_north + R[2, 1] * earth_down
    e2 = R[0, 2] * earth_north + R[2, 2] * earth_down
    de0 = -R[1, 0] * earth_north
    de1 = -R[1, 1] * earth_north
    de2 = -R[1, 2] * earth_north
    wx, wy, wz = wx - e0, wy - e1, wz - e2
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
    # the earth's rate turns with the heading: omega's derivative in psi is -de
    Phi[3, 6] += (-de1 * v2 + de2 * v1) * dt * -1.0
    Phi[4, 6] += (-de2 * v0 + de0 * v2) * dt * -1.0
    Phi[5, 6] += (-de0 * v1 + de1 * v0) * dt * -1.0
    Phi[6, 6] += ((-de1) * sf + (-de2) * cf) / ct * dt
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
    decay = 1.0 - current_rate * dt
    for i in range(18, min(n, 20)):
        Phi[i, i] = decay
        x_next[i] = x[i] * decay
    if n > 20 and wave_frequency > 0.0:  # the waves' pressure head and its rate: a damped oscillator
        we, zeta = wave_frequency, wave_damping
        Phi[20, 21] = dt
        Phi[21, 20] = -we * we * dt
        Phi[21, 21] = 1.0 - 2.0 * zeta * we * dt
        x_next[20] = x[20] + x[21] * dt
        x_next[21] = x[21] + (-we * we * x[20] - 2.0 * zeta * we * x[21]) * dt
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
    for i in range(18, min(P.shape[0], 20)):
        P[i, i] += q[7] * dt
    if P.shape[0] > 21:  # the wave oscillator's driving noise: its steady sigma is the one told, 4 zeta w^3 sigma^2
        P[21, 21] += 4.0 * q[11] * q[10] ** 3 * q[12] * dt


@njit(cache=True, nogil=True)
def predict(x, P, omega_m, force, phi, theta, dt, q):
    """One prediction over ``dt`` [s], in place on ``x`` (16) and ``P`` (16x16); returns the corrected rates (3).

    :func:`transition` for the state and Phi, then ``P = Phi P Phi' + Q`` (:func:`add_process_noise`,
    at the velocity before the step), symmetrised.
    """
    n = x.shape[0]
    x_next, Phi, rate = transition(x, omega_m, force, phi, theta, dt, q[0], q[6], q[8], q[9], q[10], q[11])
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


@njit(cache=True, nogil=True)
def dvl_observation(x, rate, lever, phi=0.0, theta=0.0, water=False):
    """The DVL reading the state predicts and its Jacobian: (h (3) [m/s], H (3 x n)).

    ``h = (1 + k) C(delta)' (v + omega x l)``: the transducer's velocity (the origin's ``v``, states
    3-5, plus the bias-corrected rate ``rate`` [rad/s] times the lever arm ``lever`` [m], body FRD)
    in the DVL's axes, which are the body's turned by ``delta`` = (roll, pitch, yaw), states 13-15,
    ZYX as :meth:`infante_sim.sensors.DvlModel.error_model` turns them, and scaled by ``1 + k``, k
    the scale factor (state 12; a sound-speed error is one more factor of the same kind).

    The Jacobian: ``(1 + k) C'`` in v; ``C' v_l`` in k; in delta ``(1 + k) [m x] J(delta)`` with
    ``m = C' v_l`` and J the map of Euler-angle rates to body rates (C(delta + d) = C (I + [J d x]));
    in the z-gyro bias (state 10) ``(1 + k) C' (l_y, -l_x, 0)``, the rate's dependence on it.

    ``water``: the water track, through the water: ``v - R' c`` in place of ``v``, ``c`` the current
    (states 18-19, north and east [m/s]) and ``R`` the body-to-NED rotation at (``phi``, ``theta``, the
    heading state); the Jacobian then also in c, ``-(1 + k) C' R'[:, :2]``, and in the heading,
    ``(1 + k) C' R' (-c_e, c_n, 0)`` (dR/dpsi = [e_z x] R).
    """
    n = x.shape[0]
    k = x[12]
    cr, sr = math.cos(x[13]), math.sin(x[13])
    cp, sp = math.cos(x[14]), math.sin(x[14])
    cy, sy = math.cos(x[15]), math.sin(x[15])
    C = np.empty((3, 3))
    C[0, 0], C[0, 1], C[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    C[1, 0], C[1, 1], C[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    C[2, 0], C[2, 1], C[2, 2] = -sp, cp * sr, cp * cr
    vl = np.empty(3)
    vl[0] = x[3] + rate[1] * lever[2] - rate[2] * lever[1]
    vl[1] = x[4] + rate[2] * lever[0] - rate[0] * lever[2]
    vl[2] = x[5] + rate[0] * lever[1] - rate[1] * lever[0]
    d_heading = np.zeros(3)
    d_current = np.zeros((3, 2))
    if water:
        cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
        cps, sps = math.cos(x[6]), math.sin(x[6])
        Rt = np.empty((3, 3))  # R' (NED to body)
        Rt[0, 0], Rt[1, 0], Rt[2, 0] = cps * ct, cps * st * sf - sps * cf, cps * st * cf + sps * sf
        Rt[0, 1], Rt[1, 1], Rt[2, 1] = sps * ct, sps * st * sf + cps * cf, sps * st * cf - cps * sf
        Rt[0, 2], Rt[1, 2], Rt[2, 2] = -st, ct * sf, ct * cf
        current = np.zeros(3)
        current[0], current[1] = x[18], x[19]
        vl = vl - Rt @ current
        turned = np.zeros(3)  # -[e_z x]' c: the derivative of -R' c in the heading is R' of this
        turned[0], turned[1] = -x[19], x[18]
        d_heading = C.T @ (Rt @ turned)
        for i in range(3):  # -(C' R'[:, :2]), written out (a product of non-contiguous views is slow in numba)
            for j in range(2):
                d_current[i, j] = -(C[0, i] * Rt[0, j] + C[1, i] * Rt[1, j] + C[2, i] * Rt[2, j])
    m = C.T @ vl
    gain = 1.0 + k
    h = gain * m
    H = np.zeros((3, n))
    bias_arm = np.empty(3)
    bias_arm[0], bias_arm[1], bias_arm[2] = lever[1], -lever[0], 0.0
    arm = C.T @ bias_arm
    skew = np.zeros((3, 3))
    skew[0, 1], skew[0, 2] = -m[2], m[1]
    skew[1, 0], skew[1, 2] = m[2], -m[0]
    skew[2, 0], skew[2, 1] = -m[1], m[0]
    J = np.zeros((3, 3))
    J[0, 0], J[0, 2] = 1.0, -sp
    J[1, 1], J[1, 2] = cr, sr * cp
    J[2, 1], J[2, 2] = -sr, cr * cp
    SJ = skew @ J
    for i in range(3):
        for j in range(3):
            H[i, 3 + j] = gain * C[j, i]
            H[i, 13 + j] = gain * SJ[i, j]
        H[i, 10] = gain * arm[i]
        H[i, 12] = m[i]
        if water:
            H[i, 6] = gain * d_heading[i]
            H[i, 18] = gain * d_current[i, 0]
            H[i, 19] = gain * d_current[i, 1]
    return h, H
