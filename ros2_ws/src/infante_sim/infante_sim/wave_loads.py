"""First-order wave loads on the submerged hull, and the flow the hull moves through (pure core, no rclpy).

**What the plant is told of the waves**, once per step (held over it, as the command and the current are):
eleven numbers, :data:`WAVE_INPUT_NAMES`.

- ``flow``: the waves' particle velocity as a rigid motion of the water around the hull, body FRD: its
  linear part at the centre of gravity ``(u, v, w)`` [m/s] and its rotation ``(q, r)`` [rad/s] from the
  velocity's slope along the hull (``q = -dw/dx``, ``r = dv/dx``: the water's vertical velocity growing
  towards the nose is the hull pitching nose-down relative to it). The model's hydrodynamic terms (lift,
  drag, Munk moments, fins) take the velocity relative to this flow; its rigid-body terms take the
  velocity relative to the current (:func:`infante_sim.model.state_rates`).
- ``loads``: the forces ``(X, Y, Z)`` [N] and moments ``(K, M, N)`` [N m] on a captive hull, body FRD,
  about the centre of gravity: **Froude-Krylov** (the undisturbed wave's pressure gradient over the
  displaced volume, ``rho A(x) a(x)`` per strip, summed along the hull at the centre of buoyancy's
  height) plus **diffraction through the added mass** (the added-mass matrix of the seed's Table 2
  times the water's acceleration as a rigid motion, fitted along the hull as the velocity is).

This is the Morison / slender-body form (Fossen, Handbook 2nd ed., sec. 10.4; the analytical
first-order loads of a submerged body of revolution in ASME J. OMAE 143(3) 031202): linear in the
wave amplitude, each component's loads decaying as ``exp(-k z)`` with the strips' depth, and a
vehicle in a uniform wave acceleration (a swell far longer than the hull) carried with the water
exactly (``m = rho V``: the seed's vehicle is neutral), the check that the two halves agree.

**The hull** is the viewers' profile (:data:`infante_sim.vehicle_mesh.PROFILE`) with its radius scaled
so the displaced volume is the seed's ``B / (rho g)`` and its stations shifted so the volume's
centroid is at the centre of gravity's x (the seed puts the centre of buoyancy straight above it).

**Left out, and why**: the mean second-order suction towards the surface (quadratic in the
amplitude: a slow, mean heave force and pitch moment that a depth controller's integral action
takes as a bias; it matters for a hull within about one diameter of the surface, where the
linear theory here is itself out of its range); the radiation damping of the hull's own wave
making (small at INFANTE's depths: its e^(-2kz) falls to ~5 % at 5 m for a 6 s wave); the part of
the hull above the instantaneous surface (linear theory takes the hull as submerged, the
kinematics above the mean surface as at it).
"""

from __future__ import annotations

import math

import numpy as np

from infante_sim.params import InfanteParameters
from infante_sim.vehicle_mesh import HULL_RADIUS_M, PROFILE

RHO = 1025.0  # sea water [kg/m^3], as infante_sim.waves
WAVE_INPUT_NAMES = ("flow_u", "flow_v", "flow_w", "flow_q", "flow_r",
                    "load_x", "load_y", "load_z", "load_k", "load_m", "load_n")
N_WAVE_INPUTS = len(WAVE_INPUT_NAMES)
STRIPS = 16
N_ADDED = 9  # X_udot, Y_vdot, Y_rdot, N_vdot, N_rdot, Z_wdot, Z_qdot, M_wdot, M_qdot


def hull_strips(params: InfanteParameters, strips: int = STRIPS) -> tuple[np.ndarray, np.ndarray]:
    """The hull as ``strips`` slices: their centres in the body frame FRD [m] (S, 3) and masses ``rho A dx`` [kg] (S,).

    The slices lie on the hull's axis at the centre of buoyancy's height (``z = -bg_distance``); the
    masses sum to ``B / g`` and their first moment along x is zero (see the module docstring).
    """
    xs = [x for x, _ in PROFILE]
    fractions = [f for _, f in PROFILE]
    edges = np.linspace(min(xs), max(xs), strips + 1)
    centres = 0.5 * (edges[:-1] + edges[1:])
    widths = np.diff(edges)
    radius = HULL_RADIUS_M * np.interp(centres, xs[::-1], fractions[::-1])
    volume = math.pi * radius ** 2 * widths
    displaced = params.buoyancy / params.gravity  # rho V [kg]
    mass = volume / volume.sum() * displaced
    centroid = float(np.sum(mass * centres) / mass.sum())
    positions = np.zeros((strips, 3))
    positions[:, 0] = centres - centroid
    positions[:, 2] = -params.bg_distance
    return positions, mass


def added_masses(params: InfanteParameters) -> np.ndarray:
    """The added-mass coefficients the diffraction loads take, in :data:`N_ADDED`'s order [kg, kg m, kg m^2]."""
    p = params
    return np.array([p.X_udot, p.Y_vdot, p.Y_rdot, p.N_vdot, p.N_rdot, p.Z_wdot, p.Z_qdot, p.M_wdot, p.M_qdot])


def field_arrays(field) -> tuple[np.ndarray, float]:
    """An :class:`infante_sim.waves.WaveField` as one (6, N) array (w, k, a, cos beta, sin beta, eps) and its depth."""
    return (np.ascontiguousarray(np.vstack([field.w, field.k, field.a, np.cos(field.beta), np.sin(field.beta),
                                            field.eps]), dtype=np.float64), float(field.depth_m))


def no_field() -> np.ndarray:
    """The (6, 0) array of a flat sea: :func:`wave_inputs` then gives zeros."""
    return np.zeros((6, 0))


def wave_inputs(t, state, field, water_depth, stations, strip_mass, added, out):
    """The eleven wave inputs (:data:`WAVE_INPUT_NAMES`) at sim time ``t`` [s] and ``state``, into ``out``.

    ``field`` (6, N) and ``water_depth`` [m] (inf: deep) from :func:`field_arrays`; ``stations`` (S, 3)
    and ``strip_mass`` (S,) from :func:`hull_strips`; ``added`` (9,) from :func:`added_masses`. The
    arithmetic is written once, in scalar Python that numba compiles (:mod:`infante_sim.compiled_model`
    compiles this very function). Components travel towards beta with phase
    ``w t - k (x cos beta + y sin beta) + eps`` (:mod:`infante_sim.waves`).
    """
    for i in range(11):
        out[i] = 0.0
    n = field.shape[1]
    if n == 0:
        return out
    north, east, down = state[0], state[1], state[2]
    phi, theta, psi = state[3], state[4], state[5]
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    spsi, cpsi = math.sin(psi), math.cos(psi)
    # R (body FRD -> NED), row-major
    r00, r01, r02 = cpsi * cth, cpsi * sth * sphi - spsi * cphi, cpsi * sth * cphi + spsi * sphi
    r10, r11, r12 = spsi * cth, spsi * sth * sphi + cpsi * cphi, spsi * sth * cphi - cpsi * sphi
    r20, r21, r22 = -sth, cth * sphi, cth * cphi
    finite = water_depth < 1e300
    strips = stations.shape[0]
    where = np.empty((strips, 3))  # each strip's position, NED [m]
    for s in range(strips):
        bx, by, bz = stations[s, 0], stations[s, 1], stations[s, 2]
        where[s, 0] = north + r00 * bx + r01 * by + r02 * bz
        where[s, 1] = east + r10 * bx + r11 * by + r12 * bz
        where[s, 2] = down + r20 * bx + r21 * by + r22 * bz
    # strips evenly spaced and all below the still surface, in deep water: along the hull each
    # component's phase grows by one step and its decay falls by one factor, so two rotations and one
    # exponential per component stand for the strips' (the same sums, to rounding)
    even = strips > 1 and not finite
    for s in range(strips):
        if where[s, 2] <= 0.0:
            even = False
        if s > 0:
            for i in range(3):
                if abs(where[s, i] - where[s - 1, i] - (where[1, i] - where[0, i])) > 1e-9:
                    even = False
    ned = np.zeros((strips, 6))  # each strip's water velocity and acceleration, NED
    for j in range(n):
        w = field[0, j]
        k = field[1, j]
        aw = field[2, j] * w
        aw2 = aw * w
        cb = field[3, j]
        sb = field[4, j]
        if even:
            ph = w * t - k * (where[0, 0] * cb + where[0, 1] * sb) + field[5, j]
            step = -k * ((where[1, 0] - where[0, 0]) * cb + (where[1, 1] - where[0, 1]) * sb)
            c = math.cos(ph)
            sn = math.sin(ph)
            cd = math.cos(step)
            sd = math.sin(step)
            e = math.exp(-k * where[0, 2])
            fall = math.exp(-k * (where[1, 2] - where[0, 2]))
            for s in range(strips):
                _add_component(ned, s, aw, aw2, cb, sb, c, sn, e, e)
                c, sn = c * cd - sn * sd, sn * cd + c * sd
                e *= fall
            continue
        for s in range(strips):
            z = where[s, 2] if where[s, 2] > 0.0 else 0.0
            ph = w * t - k * (where[s, 0] * cb + where[s, 1] * sb) + field[5, j]
            if finite:
                kh = k * water_depth
                if kh > 350.0:
                    kh = 350.0
                rest = k * (water_depth - z)
                if rest > 350.0:
                    rest = 350.0
                eh = math.cosh(rest) / math.sinh(kh)
                ev = math.sinh(rest) / math.sinh(kh)
            else:
                eh = math.exp(-k * z)
                ev = eh
            _add_component(ned, s, aw, aw2, cb, sb, math.cos(ph), math.sin(ph), eh, ev)
    body = np.empty((strips, 6))  # the same, body FRD: R^T v
    fk = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    for s in range(strips):
        for i in (0, 3):
            vn, ve, vd = ned[s, i], ned[s, i + 1], ned[s, i + 2]
            body[s, i] = r00 * vn + r10 * ve + r20 * vd
            body[s, i + 1] = r01 * vn + r11 * ve + r21 * vd
            body[s, i + 2] = r02 * vn + r12 * ve + r22 * vd
        bx, by, bz = stations[s, 0], stations[s, 1], stations[s, 2]
        ms = strip_mass[s]
        # Froude-Krylov: rho A dx a at the strip, its moment about the centre of gravity (r x F)
        f0, f1, f2 = ms * body[s, 3], ms * body[s, 4], ms * body[s, 5]
        fk[0] += f0
        fk[1] += f1
        fk[2] += f2
        fk[3] += by * f2 - bz * f1
        fk[4] += bz * f0 - bx * f2
        fk[5] += bx * f1 - by * f0
    # each column fitted along the hull as v(x) = v0 + slope x, weighted by the strips' masses
    total = 0.0
    sx = 0.0
    sxx = 0.0
    for s in range(strips):
        total += strip_mass[s]
        sx += strip_mass[s] * stations[s, 0]
        sxx += strip_mass[s] * stations[s, 0] * stations[s, 0]
    det = total * sxx - sx * sx
    at_cg = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    slope = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    for i in range(6):
        ssum = 0.0
        sxy = 0.0
        for s in range(strips):
            ssum += strip_mass[s] * body[s, i]
            sxy += strip_mass[s] * body[s, i] * stations[s, 0]
        slope[i] = (total * sxy - sx * ssum) / det
        at_cg[i] = (ssum - slope[i] * sx) / total
    v0 = at_cg[0:3]
    vs = slope[0:3]
    a0 = at_cg[3:6]
    acs = slope[3:6]
    X_udot, Y_vdot, Y_rdot, N_vdot, N_rdot, Z_wdot, Z_qdot, M_wdot, M_qdot = (
        added[0], added[1], added[2], added[3], added[4], added[5], added[6], added[7], added[8])
    # the water's acceleration as a rigid motion: (du, dv, dw) = a0, dq = -d(a_z)/dx, dr = d(a_y)/dx
    qd = -acs[2]
    rd = acs[1]
    out[0] = v0[0]
    out[1] = v0[1]
    out[2] = v0[2]
    out[3] = -vs[2]
    out[4] = vs[1]
    # diffraction: minus the added-mass matrix (the coefficients are negative) times that acceleration
    out[5] = fk[0] - X_udot * a0[0]
    out[6] = fk[1] - (Y_vdot * a0[1] + Y_rdot * rd)
    out[7] = fk[2] - (Z_wdot * a0[2] + Z_qdot * qd)
    out[8] = fk[3]
    out[9] = fk[4] - (M_wdot * a0[2] + M_qdot * qd)
    out[10] = fk[5] - (N_vdot * a0[1] + N_rdot * rd)
    return out


def _add_component(ned, s, aw, aw2, cb, sb, c, sn, eh, ev):
    """One component's velocity and acceleration (NED) added to strip ``s``.

    ``aw = a w``, ``aw2 = a w^2``; ``cb, sb`` its direction's cosine and sine, ``c, sn`` its phase's,
    ``eh, ev`` its decays.
    """
    ned[s, 0] += aw * eh * c * cb
    ned[s, 1] += aw * eh * c * sb
    ned[s, 2] -= aw * ev * sn
    ned[s, 3] -= aw2 * eh * sn * cb
    ned[s, 4] -= aw2 * eh * sn * sb
    ned[s, 5] -= aw2 * ev * c


class WaveLoads:
    """A wave field and a hull together: :meth:`inputs` at a time and a state (the Python reference path)."""

    def __init__(self, field, params: InfanteParameters, strips: int = STRIPS):
        self.field, self.water_depth = field_arrays(field)
        self.stations, self.strip_mass = hull_strips(params, strips)
        self.added = added_masses(params)

    def inputs(self, t: float, state) -> np.ndarray:
        """The eleven wave inputs (:data:`WAVE_INPUT_NAMES`) at ``t`` [s] and ``state`` (16,)."""
        out = np.zeros(N_WAVE_INPUTS)
        return wave_inputs(float(t), np.asarray(state, dtype=np.float64), self.field, self.water_depth,
                           self.stations, self.strip_mass, self.added, out)
