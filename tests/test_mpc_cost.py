"""The MPC's plan minimizes the seed's eq. (19) as written out here, move blocking included.

A double integrator, far from every bound, with a terminal cost off: the cost is a quadratic in
the Hu free inputs that this test builds from the predictions itself (the last free input held
to the end of the horizon, as Maciejowski's move blocking), and minimizes exactly. The QP the
controller poses (its weights, the uses of each input, the rate penalty from the previous input,
the predictions) must give the same plan. A wrong count of the held input's uses, a weight
squared twice, a rate penalty on the wrong pair of inputs: each moves the plan far beyond the
tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

from infante_control.common.lti import zoh_discretize
from infante_control.mpc.linear_mpc import LinearMpc, MpcSettings, PlantModel

TS, HP, HU = 0.1, 8, 3
WY, WU, WDU = 1.3, 0.7, 0.4


def model() -> PlantModel:
    return PlantModel(A=np.array([[0.0, 1.0], [0.0, -0.2]]), B=np.array([[0.0], [1.0]]), B_d=np.array([[0.0], [1.0]]),
                      C_meas=np.eye(2), C_y=np.array([[1.0, 0.0]]), C_soft=np.array([[0.0, 1.0]]),
                      u_min=np.array([-100.0]), u_max=np.array([100.0]), du_max=np.array([100.0]))


def expected_plan(x0: np.ndarray, reference: float, u_prev: float, held_input_uses: bool = True) -> np.ndarray:
    """argmin of sum_k Wy^2 (y_k - r)^2 + Wu^2 u_k^2 + Wdu^2 (u_k - u_{k-1})^2, u_k = u_{Hu-1} for k >= Hu.

    ``held_input_uses=False``: the held input's Wu term counted on one step only (a wrong ``uses``).
    """
    Ad, Bd = zoh_discretize(model().A, model().B, TS)
    S = np.zeros((HP, HU))  # u_k = S[k] @ v, v the Hu free inputs
    for k in range(HP):
        S[k, min(k, HU - 1)] = 1.0
    rows, consts, x_free, x_forced = [], [], np.zeros((2, HU)), x0.copy()
    for k in range(HP):  # y_{k+1} = consts[k] + rows[k] @ v
        x_free = Ad @ x_free + Bd @ S[k:k + 1]
        x_forced = Ad @ x_forced
        rows.append(x_free[0])
        consts.append(x_forced[0])
    G, c = np.array(rows), np.array(consts)
    D = S - np.vstack([np.zeros((1, HU)), S[:-1]])  # u_k - u_{k-1}; u_{-1} = u_prev enters below
    d0 = np.zeros(HP)
    d0[0] = -u_prev
    uses = S.T @ S if held_input_uses else np.eye(HU)
    # J = Wy^2 |G v + c - r|^2 + Wu^2 v' uses v + Wdu^2 |D v + d0|^2 ; the normal equations
    H = WY ** 2 * G.T @ G + WU ** 2 * uses + WDU ** 2 * D.T @ D
    g = WY ** 2 * G.T @ (c - reference) + WDU ** 2 * D.T @ d0
    return np.linalg.solve(H, -g)


@pytest.mark.parametrize("qp_form", ["condensed", "sparse"])
def test_the_plan_is_the_minimizer_of_the_cost_written_out(qp_form):
    settings = MpcSettings(sample_time_s=TS, prediction_horizon=HP, control_horizon=HU, output_weights=(WY,),
                           input_weights=(WU,), input_rate_weights=(WDU,), soft_limits=(100.0,),
                           terminal_cost=False, solver_eps_abs=1e-10, solver_eps_rel=1e-10, max_iterations=200000,
                           qp_form=qp_form)
    mpc = LinearMpc(model(), settings)
    x0 = np.array([0.3, -0.2])
    first = mpc.step(x0, np.array([1.0]))
    assert first.solved
    expected = expected_plan(x0, 1.0, 0.0)
    np.testing.assert_allclose(mpc.plan[:, 0], expected, atol=1e-6)
    # the held input's weight counts: with it counted once the plan is far from this one
    assert np.max(np.abs(expected - expected_plan(x0, 1.0, 0.0, held_input_uses=False))) > 1e-2
    # a second step from where the first input took the model (no innovation, so no disturbance
    # estimate): the rate penalty is from the input just applied
    Ad, Bd = zoh_discretize(model().A, model().B, TS)
    x1 = Ad @ x0 + Bd @ first.u
    assert mpc.step(x1, np.array([1.0])).solved
    np.testing.assert_allclose(mpc.plan[:, 0], expected_plan(x1, 1.0, float(first.u[0])), atol=1e-6)
