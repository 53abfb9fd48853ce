"""The model's forces and moments, term by term, against eqs. (10)-(15) written out here.

Independent of ``model.py``'s code: the generalized forces are recovered from the model's
accelerations through a mass matrix built here from the parameters, and compared with each
hydrodynamic, restoring, rigid-body and fin term of the seed's expansions computed here. The
state is chosen so that every term is non-zero, and each term is checked to be large enough
that flipping its sign moves the total far beyond the tolerance: a sign error in any one term
(``M_ww w|w|``, a Munk moment, a fin force, BG restoring ...) fails this test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from infante_sim.model import InfanteModel
from infante_sim.params import load_parameters

# Nominal INFANTE is neutrally buoyant with I_y = I_z, which zeroes two kinds of term; a vehicle
# 1 % light with a distinct I_z exercises them (the model's structure does not depend on it).
P = load_parameters().replace(buoyancy_ratio=1.01, inertia_z=1900.0)
# x, y, z, phi, theta, psi, u, v, w, p, q, r, delta_b, delta_s, delta_r, thrust: every term non-zero
STATE = [5.0, -3.0, 20.0, 0.07, -0.11, 0.4, 1.9, 0.23, -0.31, 0.05, -0.08, 0.06, 0.12, -0.09, 0.15, 180.0]
RTOL = 1e-10


def mass_matrix() -> np.ndarray:
    """Rigid body + added mass, origin at the CG (eqs. 4-9 with x_G = y_G = z_G = 0)."""
    m = P.mass
    M = np.zeros((6, 6))
    M[0, 0] = m - P.X_udot
    M[1, 1], M[1, 5] = m - P.Y_vdot, -P.Y_rdot
    M[5, 1], M[5, 5] = -P.N_vdot, P.inertia_z - P.N_rdot
    M[2, 2], M[2, 4] = m - P.Z_wdot, -P.Z_qdot
    M[4, 2], M[4, 4] = -P.M_wdot, P.inertia_y - P.M_qdot
    M[3, 3] = P.inertia_x - P.K_pdot
    return M


def expected_terms() -> dict[str, dict[str, float]]:
    """Each axis's right-hand side, term by term (N or N m), from the seed's eqs. (10)-(15)."""
    _, _, _, phi, th, _, u, v, w, p, q, r, db, ds, dr, thrust = STATE
    m, W, B, BG = P.mass, P.weight, P.buoyancy, P.bg_distance
    return {
        "X": {"X_uu u|u|": P.X_uu * u * abs(u), "X_wq w q": P.X_wq * w * q, "X_qq q^2": P.X_qq * q * q,
              "X_rr r^2": P.X_rr * r * r, "X_vv v^2": P.X_vv * v * v, "X_ww w^2": P.X_ww * w * w,
              "X_w_ds u w ds": P.X_w_ds * u * w * ds, "X_q_ds u q ds": P.X_q_ds * u * q * ds,
              "X_dsds u^2 ds^2": P.X_dsds * u * u * ds * ds, "X_dbdb u^2 db^2": P.X_dbdb * u * u * db * db,
              "X_drdr u^2 dr^2": P.X_drdr * u * u * dr * dr, "thrust": thrust,
              "-(W-B) sin(theta)": -(W - B) * math.sin(th), "m (v r - w q)": m * (v * r - w * q)},
        "Y": {"Y_uv u v": P.Y_uv * u * v, "Y_ur u r": P.Y_ur * u * r, "Y_vv v|v|": P.Y_vv * v * abs(v),
              "Y_rr r|r|": P.Y_rr * r * abs(r), "Y_dr u^2 dr": P.Y_dr * u * u * dr,
              "(W-B) cos(theta) sin(phi)": (W - B) * math.cos(th) * math.sin(phi),
              "-m (u r - w p)": -m * (u * r - w * p)},
        "Z": {"Z_uw u w": P.Z_uw * u * w, "Z_uq u q": P.Z_uq * u * q, "Z_ww w|w|": P.Z_ww * w * abs(w),
              "Z_qq q|q|": P.Z_qq * q * abs(q), "Z_ds u^2 ds": P.Z_ds * u * u * ds,
              "Z_db u^2 db": P.Z_db * u * u * db,
              "(W-B) cos(theta) cos(phi)": (W - B) * math.cos(th) * math.cos(phi),
              "m (u q - v p)": m * (u * q - v * p)},
        "K": {"K_p p": P.K_p * p, "K_pp p|p|": P.K_pp * p * abs(p),
              "-BG B cos(theta) sin(phi)": -BG * B * math.cos(th) * math.sin(phi),
              "-(I_z - I_y) q r": -(P.inertia_z - P.inertia_y) * q * r},
        "M": {"M_uw u w": P.M_uw * u * w, "M_uq u q": P.M_uq * u * q, "M_ww w|w|": P.M_ww * w * abs(w),
              "M_qq q|q|": P.M_qq * q * abs(q), "M_ds u^2 ds": P.M_ds * u * u * ds,
              "M_db u^2 db": P.M_db * u * u * db, "-BG B sin(theta)": -BG * B * math.sin(th),
              "-(I_x - I_z) p r": -(P.inertia_x - P.inertia_z) * p * r},
        "N": {"N_uv u v": P.N_uv * u * v, "N_ur u r": P.N_ur * u * r, "N_vv v|v|": P.N_vv * v * abs(v),
              "N_rr r|r|": P.N_rr * r * abs(r), "N_dr u^2 dr": P.N_dr * u * u * dr,
              "-(I_y - I_x) p q": -(P.inertia_y - P.inertia_x) * p * q},
    }


def model_forces() -> dict[str, float]:
    """The generalized forces the model applies: M @ nu_dot from its own accelerations."""
    d = InfanteModel(P).derivatives(STATE, [0.0, 0.0, 0.0, 0.0])
    u_dot, v_dot, w_dot, p_dot, q_dot, r_dot = d[6:12]
    tau = mass_matrix() @ np.array([u_dot, v_dot, w_dot, p_dot, q_dot, r_dot])
    return dict(zip("XYZKMN", tau.tolist()))


@pytest.mark.parametrize("axis", list("XYZKMN"))
def test_each_axis_equals_the_sum_of_its_terms(axis):
    terms = expected_terms()[axis]
    total = sum(terms.values())
    tolerance = RTOL * sum(abs(t) for t in terms.values())
    assert model_forces()[axis] == pytest.approx(total, abs=tolerance)
    # every term matters: flipping any one sign moves the total by 2|term| >> tolerance
    for name, value in terms.items():
        assert 2 * abs(value) > 1e3 * tolerance, f"term {name} = {value} is too small to be tested at this state"

