"""The MPC's quadratic program in its sparse form: the seed's eq. (19) as matrices (numpy, no rclpy).

Problem, at each sample::

    min  sum_{k=1..Hp} |W_y (y_k - r_k)|^2 + sum_{k=0..Hp-1} |W_u (u_k - u_t)|^2 + |W_du du_k|^2
         + (x_Hp - x_s)' P (x_Hp - x_s) + rho * eps^2 + rho_1 * eps
    s.t. x_{k+1} = A x_k + B u_k + B_d d,   y_k = C_y x_k
         u_min <= u_k <= u_max,  |du_k| <= du_max                    (hard: fin limits, fin rate)
         |y_soft,k| <= y_max + eps,  eps >= 0                         (soft: pitch, pitch rate)
         du_k = 0 for k >= Hu                                         (moves blocked after Hu)

Variables ``z = [x_1 .. x_Hp, u_0 .. u_{Hu-1}, e]`` with ``e = eps / slack_scale``; the cost is
``0.5 z' P z + q' z`` and the rows ``l <= A z <= u`` in this order: the dynamics (equalities),
the input box, the rates, the soft upper bounds, the soft lower bounds, ``e >= 0``. P and A are
built on fixed sparsity patterns (a model of the same dimensions writes its values in place);
the gradient is linear in ``[r; r_rate; x_s; u_t; u_prev]`` (:attr:`SparseQp.gradient_map`) and the
targets ``(x_s, u_t)`` are linear in the disturbance estimate and the reference
(:func:`steady_targets`). :mod:`~infante_control.mpc.condensing` eliminates the states;
:class:`~infante_control.mpc.linear_mpc.LinearMpc` folds everything per step into one matrix.

References: Maciejowski, *Predictive Control with Constraints* (2002), ch. 2-3 (move blocking,
soft constraints); Pannocchia & Rawlings, AIChE J. 49(2), 2003 (the steady-state target).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import scipy.linalg
from infante_core.errors import InputError

from infante_control.common.lti import zoh_discretize
from infante_control.mpc.settings import MpcSettings, PlantModel


@dataclasses.dataclass(frozen=True)
class Discretized:
    """The model under ZOH at the sample time, and the QP's dimensions.

    ``Ad`` (n, n), ``Bd`` (n, m), ``Bdd`` (n, nd); ny controlled, ns soft, p measured outputs;
    horizons hp, hu; nx = n hp predicted states, nu = m hu inputs, nz = nx + nu + 1 variables;
    ``slack_scale``: the slack's variable is eps / slack_scale.
    """

    Ad: np.ndarray
    Bd: np.ndarray
    Bdd: np.ndarray
    n: int
    m: int
    nd: int
    ny: int
    ns: int
    p: int
    hp: int
    hu: int
    nx: int
    nu: int
    nz: int
    slack_scale: float

    def ix(self, k: int) -> int:
        """Column of x_{k+1} in z."""
        return k * self.n

    def iu(self, j: int) -> int:
        """Column of u_j in z."""
        return self.nx + j * self.m


def discretize(model: PlantModel, settings: MpcSettings) -> Discretized:
    """Check the settings against the model, discretize it (ZOH), and size the QP.

    Raises :class:`InputError` when the weights or soft limits do not fit the model.
    """
    s = settings
    n, m = model.B.shape
    nd = model.B_d.shape[1]
    ny, ns, p = model.C_y.shape[0], model.C_soft.shape[0], model.C_meas.shape[0]
    if len(s.output_weights) != ny or len(s.input_weights) != m or len(s.input_rate_weights) != m:
        raise InputError(f"weights do not fit the model: {ny} outputs, {m} inputs")
    if len(s.soft_limits) != ns:
        raise InputError(f"soft_limits has {len(s.soft_limits)} entries, the model {ns} soft outputs")
    ts, hp, hu = s.sample_time_s, s.prediction_horizon, s.control_horizon
    Ad, Bboth = zoh_discretize(model.A, np.hstack([model.B, model.B_d]), ts)
    nx, nu = n * hp, m * hu
    # The slack's decision variable is e = eps / slack_scale. With the default 1 / rho_1 the
    # multiplier of e >= 0 is O(1) instead of rho_1, which ADMM's dual steps would take
    # hundreds of iterations to build up from zero (a cold start, a model update).
    if s.slack_scale is not None:
        sc = s.slack_scale
    else:
        sc = 1.0 / s.slack_linear_weight if s.slack_linear_weight > 0 else 1.0
    return Discretized(Ad, Bboth[:, :m], Bboth[:, m:], n, m, nd, ny, ns, p, hp, hu, nx, nu, nx + nu + 1, sc)


class CostWeights(NamedTuple):
    """Eq. (19)'s weight matrices (squared), the terminal cost, C_y' Qy C_y and each u_j's uses."""

    Qy: np.ndarray
    Ru: np.ndarray
    Sdu: np.ndarray
    P_term: np.ndarray
    Qstate: np.ndarray
    uses: np.ndarray


def cost_weights(d: Discretized, model: PlantModel, settings: MpcSettings) -> CostWeights:
    """Eq. (19)'s weights squared, the terminal cost (LQR cost-to-go or none) and input uses."""
    s, n, m, hp, hu = settings, d.n, d.m, d.hp, d.hu
    Qy = np.diag(np.square(s.output_weights))
    Ru = np.diag(np.square(s.input_weights))
    Sdu = np.diag(np.square(s.input_rate_weights))
    if s.terminal_cost:
        Qx = model.C_y.T @ Qy @ model.C_y + 1e-6 * np.eye(n)
        P_term = scipy.linalg.solve_discrete_are(d.Ad, d.Bd, Qx, Ru + Sdu + 1e-6 * np.eye(m))
    else:
        P_term = np.zeros((n, n))
    # how many prediction steps use each u_j (the last one is held to the end)
    uses = np.array([1] * (hu - 1) + [hp - hu + 1], dtype=float)
    return CostWeights(Qy, Ru, Sdu, P_term, model.C_y.T @ Qy @ model.C_y, uses)


def hessian(d: Discretized, w: CostWeights, settings: MpcSettings) -> tuple[list[tuple[int, int]], np.ndarray]:
    """Cost 0.5 z' P z + q' z with P = 2 W: its upper triangle's (pattern, values) on a fixed pattern."""
    n, m, hp, hu = d.n, d.m, d.hp, d.hu
    ix, iu, ieps, sc = d.ix, d.iu, d.nz - 1, d.slack_scale
    P_entries: dict[tuple[int, int], float] = {}

    def add_p(r0: int, c0: int, block: np.ndarray) -> None:
        for i in range(block.shape[0]):
            for j in range(block.shape[1]):
                if r0 + i <= c0 + j:
                    key = (r0 + i, c0 + j)
                    P_entries[key] = P_entries.get(key, 0.0) + 2.0 * block[i, j]

    for k in range(hp):
        add_p(ix(k), ix(k), w.Qstate + (w.P_term if k == hp - 1 else 0.0) + 1e-9 * np.eye(n))
    for j in range(hu):
        rate_diag = w.Sdu * (2.0 if j < hu - 1 else 1.0)  # (u_j - u_{j-1})^2 and (u_{j+1} - u_j)^2
        add_p(iu(j), iu(j), w.Ru * w.uses[j] + rate_diag + 1e-9 * np.eye(m))
        if j > 0:
            add_p(iu(j - 1), iu(j), -w.Sdu)
    add_p(ieps, ieps, np.array([[settings.slack_weight * sc * sc]]))
    pattern = sorted(P_entries)
    return pattern, np.array([P_entries[k] for k in pattern])


class ConstraintRows(NamedTuple):
    """The rows' matrix on its fixed pattern and where each block of rows starts."""

    pattern: list[tuple[int, int]]
    values: np.ndarray
    box: int  # the first input-box row (the dynamics rows come before it)
    rate: int  # the first rate row
    soft: int  # the first soft-bound row
    count: int  # all rows


def constraint_rows(d: Discretized, model: PlantModel) -> ConstraintRows:
    """Rows on a fixed pattern: dynamics, input box, rate, soft upper, soft lower, eps >= 0."""
    n, m, ns, hp, hu, nx, nu = d.n, d.m, d.ns, d.hp, d.hu, d.nx, d.nu
    ix, iu, ieps, sc, Ad, Bd = d.ix, d.iu, d.nz - 1, d.slack_scale, d.Ad, d.Bd
    A_entries: list[tuple[int, int, float]] = []
    row = 0
    for k in range(hp):  # x_{k+1} - A x_k - B u_j = (A x0 + Bd d if k == 0 else Bd d)
        for i in range(n):
            A_entries.append((row + i, ix(k) + i, 1.0))
        if k > 0:
            for i in range(n):
                for j in range(n):
                    A_entries.append((row + i, ix(k - 1) + j, -Ad[i, j]))
        for i in range(n):
            for j in range(m):
                A_entries.append((row + i, iu(min(k, hu - 1)) + j, -Bd[i, j]))
        row += n
    rows_box = row
    for j in range(nu):
        A_entries.append((row + j, nx + j, 1.0))
    row += nu
    rows_rate = row
    for j in range(hu):
        for i in range(m):
            A_entries.append((row + j * m + i, iu(j) + i, 1.0))
            if j > 0:
                A_entries.append((row + j * m + i, iu(j - 1) + i, -1.0))
    row += nu
    rows_soft = row
    for sign in (-1.0, 1.0):  # C_soft x_k - eps <= lim ; C_soft x_k + eps >= -lim
        for k in range(hp):
            for i in range(ns):
                for j in range(n):
                    A_entries.append((row + i, ix(k) + j, model.C_soft[i, j]))
                A_entries.append((row + i, ieps, sign * sc))
            row += ns
    A_entries.append((row, ieps, 1.0))
    row += 1
    return ConstraintRows([(r, c) for r, c, _ in A_entries], np.array([v for _, _, v in A_entries]),
                          rows_box, rows_rate, rows_soft, row)


def fixed_bounds(d: Discretized, model: PlantModel, settings: MpcSettings,
                 rows: ConstraintRows) -> tuple[np.ndarray, np.ndarray]:
    """The parts of the rows' bounds (l, u) that do not change from step to step (inf: no bound)."""
    ns, hp, hu, nu, n_rows = d.ns, d.hp, d.hu, d.nu, rows.count
    soft_lim = np.tile(np.asarray(settings.soft_limits, dtype=float), hp)
    l0 = np.zeros(n_rows)
    u0 = np.zeros(n_rows)
    nsoft = ns * hp
    l0[rows.box:rows.box + nu] = np.tile(model.u_min, hu)
    u0[rows.box:rows.box + nu] = np.tile(model.u_max, hu)
    l0[rows.rate:rows.rate + nu] = -np.tile(model.du_max, hu)
    u0[rows.rate:rows.rate + nu] = np.tile(model.du_max, hu)
    l0[rows.soft:rows.soft + nsoft] = -np.inf
    u0[rows.soft:rows.soft + nsoft] = soft_lim
    l0[rows.soft + nsoft:rows.soft + 2 * nsoft] = -soft_lim
    u0[rows.soft + nsoft:rows.soft + 2 * nsoft] = np.inf
    l0[-1], u0[-1] = 0.0, np.inf
    return l0, u0


def gradient_map(d: Discretized, model: PlantModel, w: CostWeights, settings: MpcSettings) -> tuple[np.ndarray, float]:
    """(Mq, q_eps) with q = Mq @ [r; r_rate; x_s; u_t; u_prev] and q_eps on the slack's variable."""
    n, m, ny, hp, hu, nz = d.n, d.m, d.ny, d.hp, d.hu, d.nz
    ix, iu, ts = d.ix, d.iu, settings.sample_time_s
    k_steps = np.arange(1, hp + 1)
    Mq = np.zeros((nz, ny + ny + n + m + m))
    CtQ = model.C_y.T @ w.Qy
    for k in range(hp):
        Mq[ix(k):ix(k) + n, :ny] = -2.0 * CtQ
        Mq[ix(k):ix(k) + n, ny:2 * ny] = -2.0 * CtQ * (k_steps[k] * ts)
    Mq[ix(hp - 1):ix(hp - 1) + n, 2 * ny:2 * ny + n] = -2.0 * w.P_term
    for j in range(hu):
        Mq[iu(j):iu(j) + m, 2 * ny + n:2 * ny + n + m] = -2.0 * w.Ru * w.uses[j]
    Mq[iu(0):iu(0) + m, 2 * ny + n + m:] = -2.0 * w.Sdu
    return Mq, settings.slack_linear_weight * d.slack_scale


def re_originated_states(d: Discretized, model: PlantModel) -> np.ndarray:
    """The integrator states (depth, heading), whose origin each QP moves to the current estimate.

    A_d e_i = e_i and no soft bound on them, so their origin is arbitrary; each QP is posed with
    it at the current estimate. Exact (the plan is unchanged), and it keeps the QP's data the size
    of the tracking error, not of the operating point (10 m or 400 m deep, the tenth lap of a
    circle): OSQP's relative tolerances then mean the same thing everywhere.
    """
    n, Ad = d.n, d.Ad
    return np.array([i for i in range(n) if np.allclose(Ad[:, i], np.eye(n)[:, i], atol=1e-12)
                     and not np.any(model.C_soft[:, i])], dtype=int)


class SteadyTargets(NamedTuple):
    """``[x_s; u_t] = T_d d + T_r r + T_rate r_rate`` (the terminal state and the input target)."""

    T_d: np.ndarray
    T_r: np.ndarray
    T_rate: np.ndarray


def steady_targets(d: Discretized, model: PlantModel, settings: MpcSettings,
                   origin_states: np.ndarray) -> SteadyTargets:
    """The steady-state target (x_s, u_t) as linear maps of the disturbance and the reference.

    ``x_s = A x_s + B u_s + B_d d, C_y x_s = r`` (least squares: a pseudo-inverse). A ramp reference
    r + rate t (a turn's heading) has no steady state: with ``ramp_target`` the terminal target is
    the steady *motion* along it at the horizon's end, the integrator states growing by ts rate per
    step, the others constant, so that (I - A) x_s - B u_s = B_d d - ts S rate and C_y x_s = r + Hp
    ts rate (S: the output rates on the integrator states). Without it the terminal cost pulls
    towards a steady state that lags the ramp (0.37 m of cross-track on the 100 m circle, plain LOS).
    """
    n, m, nd, ny, hp = d.n, d.m, d.nd, d.ny, d.hp
    target_pinv = np.linalg.pinv(np.block([[np.eye(n) - d.Ad, -d.Bd], [model.C_y, np.zeros((ny, m))]]))
    T_d = target_pinv @ np.vstack([d.Bdd, np.zeros((ny, nd))])
    T_r = target_pinv @ np.vstack([np.zeros((n, ny)), np.eye(ny)])
    ts = settings.sample_time_s
    S = np.zeros((n, ny))
    S[origin_states] = np.linalg.pinv(model.C_y[:, origin_states])
    T_rate = target_pinv @ np.vstack([-ts * S, hp * ts * np.eye(ny)]) * float(settings.ramp_target)
    return SteadyTargets(T_d, T_r, T_rate)


@dataclasses.dataclass(frozen=True)
class SparseQp:
    """The sparse QP of one (model, settings) pair: every part that does not change from step to step."""

    dims: Discretized
    weights: CostWeights
    P_pattern: list[tuple[int, int]]
    P_values: np.ndarray
    rows: ConstraintRows
    l0: np.ndarray
    u0: np.ndarray
    gradient_map: np.ndarray
    q_eps: float
    origin_states: np.ndarray
    targets: SteadyTargets


def formulate(model: PlantModel, settings: MpcSettings) -> SparseQp:
    """The sparse QP of ``model`` under ``settings`` (raises :class:`InputError` when they do not fit)."""
    d = discretize(model, settings)
    weights = cost_weights(d, model, settings)
    P_pattern, P_values = hessian(d, weights, settings)
    rows = constraint_rows(d, model)
    l0, u0 = fixed_bounds(d, model, settings, rows)
    Mq, q_eps = gradient_map(d, model, weights, settings)
    origin = re_originated_states(d, model)
    return SparseQp(d, weights, P_pattern, P_values, rows, l0, u0, Mq, q_eps, origin,
                    steady_targets(d, model, settings, origin))
