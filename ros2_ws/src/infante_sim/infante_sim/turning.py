"""How honest the horizontal plane is: the turning circle and its sensitivity to what is assumed (pure).

The seed's Table 2 gives the sway and yaw added masses, the quadratic cross-flow terms and
the rudder's force and moment, but no linear sway/yaw terms (Y_uv, Y_ur, N_uv, N_ur) nor I_z.
The model copies the linear terms from the vertical plane "by axisymmetry" (``source:
axisymmetry`` in ``infante_params.yaml``), which Table 2 itself contradicts: the heave added mass
(-Z_wdot = 4617 kg) is 2.7 times the sway one (-Y_vdot = 1715 kg), so the ideal-fluid (Munk)
part of the yaw moment, ``-(Y_vdot - X_udot) u v``, is 1573.5 kg u v where pitch has
``-(Z_wdot - X_udot)`` = 4475.1 kg u w. :func:`munk_rescaled` keeps the rest of N_uv (the
lifting part, M_uw minus its Munk part, still copied) and puts the yaw Munk term in its place.

:func:`sensitivity` gives the steady turning diameter at a held rudder for each assumed
coefficient scaled up and down, and for the Munk-rescaled N_uv (the README's table).

What the model couples, and what not: surge with both planes (X_vv, X_rr, X_ww, X_qq, X_wq, fin
drag), roll with pitch and yaw through the kinematics and the restoring moment only. Not in it:
the cross-plane added-mass (Coriolis) terms of eqs. (10)-(15) (X_vr, Y_wp, Y_pq, Z_vp, Z_rp,
M_vp, M_rp, N_wp, N_pq), and any roll moment from sway or yaw (K_v, K_r), so a turn makes no
heel. At straight, level trim those products of two perturbations linearize to zero (the 12x12
Jacobian has no coupling whatever they are); they act in turns and dives combined. Table 2's
added masses would fix the Coriolis ones for an ideal fluid, but not the viscous parts that
dominate at these angles of attack, and the seed gives no manoeuvre to check them against; they
are left out rather than added unverified.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from infante_sim.linearize import trim, trimmed_state
from infante_sim.params import InfanteParameters
from infante_sim.simulator import Simulator

#: The horizontal-plane coefficients the seed does not give (assumed), as the sensitivity varies them.
ASSUMED = ("Y_uv", "Y_ur", "N_uv", "N_ur", "inertia_z")


def yaw_munk_kg(params: InfanteParameters) -> float:
    """The ideal-fluid (Munk) yaw moment coefficient -(Y_vdot - X_udot) [kg] (N = this * u v, destabilizing)."""
    return -(params.Y_vdot - params.X_udot)


def pitch_munk_kg(params: InfanteParameters) -> float:
    """The ideal-fluid (Munk) pitch moment coefficient -(Z_wdot - X_udot) [kg] (M = this * u w)."""
    return -(params.Z_wdot - params.X_udot)


def munk_rescaled(params: InfanteParameters) -> InfanteParameters:
    """The plant with N_uv's Munk part taken from the sway added mass instead of the heave one.

    The axisymmetric copy is N_uv = -M_uw = -(Munk_pitch + lift); this keeps the lifting part and
    swaps the Munk part: N_uv = -(Munk_yaw + M_uw - Munk_pitch).
    """
    lift = params.M_uw - pitch_munk_kg(params)
    return params.replace(N_uv=-(yaw_munk_kg(params) + lift))


def turning_diameter(params: InfanteParameters, rudder_rad: float = 0.2, speed_mps: float = 2.0,
                     duration_s: float = 600.0, dt: float = 0.05) -> float:
    """The steady turning circle's diameter [m] at a held rudder [rad] and the trim thrust of ``speed_mps``.

    The open-loop run of the seed's Fig. 7: planes at trim, the circle fitted to the track's
    last third. ``inf`` when the vehicle does not settle in a turn (a track that does not close).
    """
    point = trim(params, speed_mps)
    sim = Simulator(params, dt=dt, initial_state=trimmed_state(params, speed_mps, 10.0))
    command = list(point.command)
    command[2] = rudder_rad
    sim.apply_command(command)
    xs, ys = [], []
    steps = int(round(duration_s / dt))
    for k in range(steps):
        sim.step()
        if k >= 2 * steps // 3:
            xs.append(sim.state[0])
            ys.append(sim.state[1])
    x, y = np.array(xs), np.array(ys)
    cx, cy, radius = fit_circle(x, y)
    residual = float(np.max(np.abs(np.hypot(x - cx, y - cy) - radius)))
    return 2 * radius if residual < 0.05 * radius + 0.5 else math.inf


def fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle through points (Kasa fit): (centre x, centre y, radius), in their units."""
    a = np.c_[2 * x, 2 * y, np.ones(len(x))]
    b = x**2 + y**2
    cx, cy, c = np.linalg.lstsq(a, b, rcond=None)[0]
    return float(cx), float(cy), float(math.sqrt(max(c + cx**2 + cy**2, 0.0)))


@dataclasses.dataclass(frozen=True)
class SensitivityRow:
    """One case of the turning-circle sensitivity: what was changed, to what, and the diameter [m]."""

    case: str
    coefficient: str
    value: float
    diameter_m: float


def sensitivity(params: InfanteParameters, rudder_rad: float = 0.2, factors=(0.5, 1.5)) -> list[SensitivityRow]:
    """The turning diameter at ``rudder_rad`` [rad] for each case of the sensitivity.

    The model as it is, each assumed coefficient times each factor, and N_uv with its Munk part
    from the sway added mass.
    """
    rows = [SensitivityRow("as modelled", "-", math.nan, turning_diameter(params, rudder_rad))]
    for name in ASSUMED:
        for f in factors:
            changed = params.replace(**{name: getattr(params, name) * f})
            rows.append(SensitivityRow(f"{name} x {f:g}", name, getattr(changed, name),
                                       turning_diameter(changed, rudder_rad)))
    rescaled = munk_rescaled(params)
    rows.append(SensitivityRow("N_uv with the yaw Munk term", "N_uv", rescaled.N_uv,
                               turning_diameter(rescaled, rudder_rad)))
    return rows
