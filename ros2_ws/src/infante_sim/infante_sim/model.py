"""6-DOF nonlinear model of the INFANTE AUV (pure Python core, no rclpy).

Equations: the seed's rigid-body eqs. (4)-(9) with the origin at the centre of gravity
(x_G = y_G = z_G = 0, products of inertia zero), the hydrodynamic expansions (10)-(15) with
the coefficients of :mod:`infante_sim.params`, restoring forces of a vehicle whose centre of
buoyancy sits ``bg_distance`` above its centre of gravity, and the kinematics (1)-(3).

Frames: world NED (x north, y east, z down; depth = z), body FRD (x forward, y starboard,
z down). Velocities ``nu = [u, v, w, p, q, r]`` are relative to the water; with an ocean
current ``current_ned`` [m/s] the position rate is ``J1(eta2) nu[:3] + current_ned``
(Fossen's relative-velocity form, exact for a constant irrotational current). Waves
(:mod:`infante_sim.wave_loads`) add a flow the hydrodynamic terms see (nu minus the waves' velocity
and rotation at the hull) and their first-order loads on the right-hand side; on a flat sea the
arithmetic is the one without them, to the last bit.

State vector, shape (16,)::

    0-2   x, y, z          position of the CG, NED [m]
    3-5   phi, theta, psi  roll, pitch, yaw (ZYX Euler, NED -> FRD) [rad]
    6-8   u, v, w          linear velocity relative to water, body FRD [m/s]
    9-11  p, q, r          angular velocity, body FRD [rad/s]
    12-14 db, ds, dr       actual bow plane, stern plane, rudder deflection [rad]
    15    thrust           actual propeller thrust along body x [N]

Command, shape (4,): commanded ``[delta_b, delta_s, delta_r, thrust]`` [rad, rad, rad, N].
Each fin follows a first-order servo lag, rate limited; thrust a first-order lag. Commands
beyond the limits are saturated here (the simulator also flags them).

Sign conventions: a positive bow or stern plane deflection gives upward lift (Z < 0); the
bow plane then pitches the nose up, the stern plane pitches it down. A positive rudder
deflection gives a starboard force at the stern and turns the nose to port (N < 0).

The derivative is written in scalar Python (no numpy inside) because a 16-state RK4 step
is dominated by call overhead: this is ~5x faster than the same code on small arrays.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from infante_sim.params import InfanteParameters

_HOT_COEFFICIENTS = (
    "mass", "X_uu", "X_wq", "X_qq", "X_rr", "X_vv", "X_ww", "X_w_ds", "X_q_ds", "X_dsds", "X_dbdb", "X_drdr",
    "Y_uv", "Y_ur", "Y_vv", "Y_rr", "Y_dr", "Z_uw", "Z_uq", "Z_ww", "Z_qq", "Z_ds", "Z_db", "K_p", "K_pp",
    "M_uw", "M_uq", "M_ww", "M_qq", "M_ds", "M_db", "N_uv", "N_ur", "N_vv", "N_rr", "N_dr",
    "inertia_x", "inertia_y", "inertia_z", "fin_limit", "fin_rate_limit", "fin_time_constant",
    "thrust_min", "thrust_max", "thrust_time_constant")
STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r",
               "delta_b", "delta_s", "delta_r", "thrust")
N_STATES = len(STATE_NAMES)
#: the waves' eleven inputs on a flat sea (infante_sim.wave_loads.WAVE_INPUT_NAMES)
NO_WAVES = (0.0,) * 11
IX = {name: i for i, name in enumerate(STATE_NAMES)}


class InfanteModel:
    """Continuous-time dynamics ``x_dot = f(x, command, current_ned)`` of INFANTE.

    Parameters
    ----------
    params : InfanteParameters
        Dimensional coefficients (SI units).
    """

    def __init__(self, params: InfanteParameters):
        self.params = params
        p = params
        m = p.mass
        # Mass matrix blocks (rigid body + added mass), inverted once.
        self._inv_surge = 1.0 / (m - p.X_udot)
        self._inv_roll = 1.0 / (p.inertia_x - p.K_pdot)
        # heave/pitch: [[m - Z_wdot, -Z_qdot], [-M_wdot, I_y - M_qdot]]
        self._hp = _inverse2(m - p.Z_wdot, -p.Z_qdot, -p.M_wdot, p.inertia_y - p.M_qdot)
        # sway/yaw: [[m - Y_vdot, -Y_rdot], [-N_vdot, I_z - N_rdot]]
        self._sy = _inverse2(m - p.Y_vdot, -p.Y_rdot, -p.N_vdot, p.inertia_z - p.N_rdot)
        self._w_minus_b = p.weight - p.buoyancy
        self._bg_b = p.bg_distance * p.buoyancy
        # The coefficients as one tuple, unpacked into locals per call (attribute lookups on
        # the frozen dataclass dominated the derivative's cost): the 45 of _HOT_COEFFICIENTS,
        # 1/(m - X_udot), 1/(I_x - K_pdot), the heave/pitch and sway/yaw inverses (4 each),
        # W - B and BG B.
        self.coefficients = (tuple(getattr(p, name) for name in _HOT_COEFFICIENTS)
                             + (self._inv_surge, self._inv_roll) + self._hp + self._sy
                             + (self._w_minus_b, self._bg_b))

    # ------------------------------------------------------------------ dynamics
    def derivatives(self, x: Sequence[float], command: Sequence[float],
                    current_ned: Sequence[float] = (0.0, 0.0, 0.0), wave: Sequence[float] = NO_WAVES) -> list[float]:
        """The state derivative of eqs. (1)-(15).

        Parameters
        ----------
        x : sequence of 16 floats
            The state (see the module docstring for the order and units).
        command : sequence of 4 floats
            Commanded [delta_b, delta_s, delta_r, thrust] [rad, rad, rad, N].
        current_ned : sequence of 3 floats
            Ocean current in NED [m/s].
        wave : sequence of 11 floats
            The waves' flow and loads (:mod:`infante_sim.wave_loads`); zeros on a flat sea.

        Returns
        -------
        list of 16 floats
            d/dt of each state (its unit per second).

        Examples
        --------
        In trimmed level flight at 2 m/s nothing changes but the position:

        >>> from infante_sim.linearize import trimmed_state
        >>> from infante_sim.params import load_parameters
        >>> p = load_parameters()
        >>> x = trimmed_state(p, 2.0, depth=10.0)
        >>> d = InfanteModel(p).derivatives(x, [x[12], x[13], x[14], x[15]])
        >>> round(float(d[0]), 6), bool(max(abs(float(v)) for v in d[2:]) < 1e-6)
        (2.0, True)
        """
        return list(state_rates(x, command, current_ned, wave, self.coefficients))

    # ------------------------------------------------------------------ integration
    def step(self, x: Sequence[float], command: Sequence[float], dt: float,
             current_ned: Sequence[float] = (0.0, 0.0, 0.0), substeps: int = 1,
             wave: Sequence[float] = NO_WAVES) -> list[float]:
        """Advance the state by ``dt`` [s] with classic RK4 in ``substeps`` equal substeps.

        The command, the current and the waves' inputs are held constant over the step (zero-order
        hold: at 0.05 s a 4 s wave's phase moves 0.08 rad within it).
        """
        h = dt / substeps
        f = self.derivatives
        state = list(x)
        for _ in range(substeps):
            k1 = f(state, command, current_ned, wave)
            s2 = [a + 0.5 * h * b for a, b in zip(state, k1)]
            k2 = f(s2, command, current_ned, wave)
            s3 = [a + 0.5 * h * b for a, b in zip(state, k2)]
            k3 = f(s3, command, current_ned, wave)
            s4 = [a + h * b for a, b in zip(state, k3)]
            k4 = f(s4, command, current_ned, wave)
            h6 = h / 6.0
            state = [a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                     for a, b1, b2, b3, b4 in zip(state, k1, k2, k3, k4)]
        return state


def state_rates(x, command, current_ned, wave, coefficients):
    """d/dt of the 16 states, eqs. (1)-(15): the model's arithmetic, written once.

    ``wave`` is the waves' eleven inputs (:data:`infante_sim.wave_loads.WAVE_INPUT_NAMES`: the flow's
    velocity and rotation, body FRD [m/s, rad/s], and the first-order loads [N, N m]; all zero on a
    flat sea, :data:`NO_WAVES`). ``coefficients`` is :attr:`InfanteModel.coefficients` (57 numbers, see there). The
    function uses only what numba compiles (scalars, ``math``, tuple unpacking, ``_clip``):
    :mod:`infante_sim.compiled_model` compiles this very function, so the Python reference and
    the compiled plant cannot drift apart. Returns a tuple of 16 floats.
    """
    (m, X_uu, X_wq, X_qq, X_rr, X_vv, X_ww, X_w_ds, X_q_ds, X_dsds, X_dbdb, X_drdr,
     Y_uv, Y_ur, Y_vv, Y_rr, Y_dr, Z_uw, Z_uq, Z_ww, Z_qq, Z_ds, Z_db, K_p, K_pp,
     M_uw, M_uq, M_ww, M_qq, M_ds, M_db, N_uv, N_ur, N_vv, N_rr, N_dr, I_x, I_y, I_z,
     lim, rate, tau, t_min, t_max, tau_t, inv_surge, inv_roll, a11, a12, a21, a22, b11, b12, b21, b22,
     wmb, bgb) = coefficients
    _, _, _, phi, theta, psi, u, v, w, pr, q, r, db, ds, dr, thrust = x
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    spsi, cpsi = math.sin(psi), math.cos(psi)

    # ---------------- the water the hull moves through: the current's (nu is relative to it) and the
    # waves' flow (infante_sim.wave_loads: its velocity at the CG and its rotation along the hull)
    ur, vr, wr, qr, rr = u - wave[0], v - wave[1], w - wave[2], q - wave[3], r - wave[4]
    uu = ur * ur

    # ---------------- forces and moments on the right-hand side: hydrodynamic (on the velocity
    # relative to the water), restoring, rigid body (on nu), and the waves' first-order loads
    fx = (X_uu * ur * abs(ur) + X_wq * wr * qr + X_qq * qr * qr + X_rr * rr * rr
          + X_vv * vr * vr + X_ww * wr * wr + X_w_ds * ur * wr * ds + X_q_ds * ur * qr * ds
          + uu * (X_dsds * ds * ds + X_dbdb * db * db + X_drdr * dr * dr)
          + thrust - wmb * sth
          + m * (v * r - w * q) + wave[5])
    fy = (Y_uv * ur * vr + Y_ur * ur * rr + Y_vv * vr * abs(vr) + Y_rr * rr * abs(rr)
          + Y_dr * uu * dr + wmb * cth * sphi
          - m * (u * r - w * pr) + wave[6])
    fz = (Z_uw * ur * wr + Z_uq * ur * qr + Z_ww * wr * abs(wr) + Z_qq * qr * abs(qr)
          + uu * (Z_ds * ds + Z_db * db) + wmb * cth * cphi
          + m * (u * q - v * pr) + wave[7])
    mk = (K_p * pr + K_pp * pr * abs(pr) - bgb * cth * sphi
          - (I_z - I_y) * q * r + wave[8])
    mm = (M_uw * ur * wr + M_uq * ur * qr + M_ww * wr * abs(wr) + M_qq * qr * abs(qr)
          + uu * (M_ds * ds + M_db * db) - bgb * sth
          - (I_x - I_z) * pr * r + wave[9])
    mn = (N_uv * ur * vr + N_ur * ur * rr + N_vv * vr * abs(vr) + N_rr * rr * abs(rr)
          + N_dr * uu * dr
          - (I_y - I_x) * pr * q + wave[10])

    # ---------------- accelerations (block-diagonal mass matrix)
    u_dot = fx * inv_surge
    v_dot = b11 * fy + b12 * mn
    r_dot = b21 * fy + b22 * mn
    w_dot = a11 * fz + a12 * mm
    q_dot = a21 * fz + a22 * mm
    p_dot = mk * inv_roll

    # ---------------- kinematics, eqs. (1)-(3): eta1_dot = J1 nu1 + current, eta2_dot = J2 nu2
    x_dot = (cpsi * cth * u + (cpsi * sth * sphi - spsi * cphi) * v
             + (cpsi * sth * cphi + spsi * sphi) * w + current_ned[0])
    y_dot = (spsi * cth * u + (spsi * sth * sphi + cpsi * cphi) * v
             + (spsi * sth * cphi - cpsi * sphi) * w + current_ned[1])
    z_dot = -sth * u + cth * sphi * v + cth * cphi * w + current_ned[2]
    tth = sth / cth
    phi_dot = pr + (sphi * q + cphi * r) * tth
    theta_dot = cphi * q - sphi * r
    psi_dot = (sphi * q + cphi * r) / cth

    # ---------------- actuators: saturated command, first-order lag, rate limit (fins)
    cb, cs, cr, ct = command
    db_dot = _clip((_clip(cb, -lim, lim) - db) / tau, -rate, rate)
    ds_dot = _clip((_clip(cs, -lim, lim) - ds) / tau, -rate, rate)
    dr_dot = _clip((_clip(cr, -lim, lim) - dr) / tau, -rate, rate)
    t_dot = (_clip(ct, t_min, t_max) - thrust) / tau_t

    return (x_dot, y_dot, z_dot, phi_dot, theta_dot, psi_dot,
            u_dot, v_dot, w_dot, p_dot, q_dot, r_dot,
            db_dot, ds_dot, dr_dot, t_dot)


def _inverse2(a: float, b: float, c: float, d: float) -> tuple[float, float, float, float]:
    det = a * d - b * c
    return d / det, -b / det, -c / det, a / det


def _clip(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


def is_finite_state(x: Sequence[float]) -> bool:
    """True when every entry of a state is finite.

    A finite sum proves it (a NaN or an infinity in any entry makes the sum NaN or infinite): one
    C loop for the common case; a sum that overflowed is looked at entry by entry.
    """
    return math.isfinite(sum(x)) or all(math.isfinite(value) for value in x)
