"""Stability of the scheduled loop while the speed changes: a parameter-dependent Lyapunov function.

Design time (cvxpy + Clarabel), no rclpy. Frozen-speed stability at every speed (the fine-grid
check of the bank) does not guarantee stability while the speed varies; a Lyapunov function
that depends on the speed does, for a bounded rate of change (Wu, Yang, Packard & Becker, Int.
J. Robust Nonlinear Control 6, 1996; Apkarian & Adams, IEEE TCST 6(1), 1998).

The loop is the interpolated closed loop ``x' = A(U) x`` (plant linearized at U with the fin
lag, the controller with the gain and filter interpolated at U; see
:func:`infante_control.design.analysis.frozen_loop`). With

    P(U) = P0 + (U - U_mid) P1     (affine in the speed U [m/s])

V = x' P(U) x decreases along every trajectory with U(t) in [U_lo, U_hi] and |U'| <= nu if

    P(U) > 0,   A(U)' P(U) + P(U) A(U) + s nu P1 < 0     for s = -1, +1

for every U. The conditions are imposed on a speed grid (0.05 m/s by default) and checked
afterwards on a grid five times finer; nu [m/s^2] is the largest rate for which they are
feasible, found by bisection up to a ceiling (``rate_max``, 100 m/s^2: a hundred times what
INFANTE's propeller can do). When one constant P satisfies them all (P1 = 0: the family is
*quadratically stable*), any rate is certified and the bisection ends at the ceiling; the
result says which. The result is a certificate for the linear parameter-varying
family (the speed a slowly varying parameter of the linearization), not for the nonlinear
vehicle far from trim.
"""

from __future__ import annotations

import math

import cvxpy as cp
import numpy as np

from infante_control.common.autopilot import PlantFamily
from infante_control.design.analysis import frozen_loop
from infante_control.design.bank_design import LoopSpec
from infante_control.design.hinf import SOLVER

#: Strictness of the LMIs (P >= I fixes the scale of the homogeneous problem).
MARGIN = 1e-6


def closed_loop_matrix(family: PlantFamily, spec: LoopSpec, points: list[dict], speed: float) -> np.ndarray:
    """A(U): the interpolated closed loop at ``speed`` [m/s] (u = K(s) y, positive feedback as designed)."""
    loop = frozen_loop(family, spec, points, speed)
    P, K = loop.plant, loop.controller
    n, nc = P.A.shape[0], K.A.shape[0]
    A = np.zeros((n + nc, n + nc))
    A[:n, :n] = P.A
    A[:n, n:] = P.B @ K.C
    A[n:, :n] = K.B @ P.C
    A[n:, n:] = K.A
    return A


def rate_feasible(matrices: dict[float, np.ndarray], rate: float) -> tuple[bool, np.ndarray | None, np.ndarray | None]:
    """Whether an affine P(U) certifies the family ``{U: A(U)}`` for |U'| <= ``rate``; and (P0, P1)."""
    speeds = sorted(matrices)
    n = matrices[speeds[0]].shape[0]
    mid = 0.5 * (speeds[0] + speeds[-1])
    P0 = cp.Variable((n, n), symmetric=True)
    P1 = cp.Variable((n, n), symmetric=True)
    eye = np.eye(n)
    cons = []
    for u in speeds:
        A = matrices[u]
        P = P0 + (u - mid) * P1
        cons.append(P >> eye)
        for sign in (-1.0, 1.0):
            M = A.T @ P + P @ A + sign * rate * P1
            cons.append((M + M.T) / 2 << -MARGIN * eye)
    problem = cp.Problem(cp.Minimize(0), cons)
    try:
        problem.solve(solver=SOLVER)
    except cp.error.SolverError:
        return False, None, None
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return False, None, None
    return True, P0.value, P1.value


def check(matrices: dict[float, np.ndarray], P0: np.ndarray, P1: np.ndarray, rate: float) -> float:
    """Worst (largest) eigenvalue of the decrease condition over ``matrices`` (negative: it holds)."""
    speeds = sorted(matrices)
    mid = 0.5 * (speeds[0] + speeds[-1])
    worst = -math.inf
    for u in speeds:
        A, P = matrices[u], P0 + (u - mid) * P1
        if np.min(np.linalg.eigvalsh(P)) <= 0:
            return math.inf
        for sign in (-1.0, 1.0):
            M = A.T @ P + P @ A + sign * rate * P1
            worst = max(worst, float(np.max(np.linalg.eigvalsh((M + M.T) / 2))))
    return worst


def quadratically_stable(matrices: dict[float, np.ndarray]) -> bool:
    """Whether one constant P >= I gives A' P + P A < 0 for every matrix (stability for any rate of change)."""
    n = next(iter(matrices.values())).shape[0]
    P = cp.Variable((n, n), symmetric=True)
    eye = np.eye(n)
    cons = [P >> eye] + [(A.T @ P + P @ A + (A.T @ P + P @ A).T) / 2 << -MARGIN * eye for A in matrices.values()]
    problem = cp.Problem(cp.Minimize(0), cons)
    try:
        problem.solve(solver=SOLVER)
    except cp.error.SolverError:
        return False
    return problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)


def rate_bound(family: PlantFamily, spec: LoopSpec, points: list[dict], step: float = 0.05,
               rate_max: float = 100.0, tolerance: float = 0.02) -> dict:
    """The largest |dU/dt| [m/s^2] certified for the loop over its bank's speed range, by bisection.

    Returns ``rate_bound_mps2`` (0 when not even a frozen-speed P(U) is found; ``rate_max`` when
    the ceiling itself is certified), whether the family is quadratically stable, the grids,
    and the fine-grid check of the certificate at that rate (its worst eigenvalue, < 0 holds).
    """
    lo, hi = points[0]["speed"], points[-1]["speed"]
    grid = {float(u): closed_loop_matrix(family, spec, points, float(u))
            for u in np.round(np.arange(lo, hi + 1e-9, step), 6)}
    fine = {float(u): closed_loop_matrix(family, spec, points, float(u))
            for u in np.round(np.arange(lo, hi + 1e-9, step / 5), 6)}
    ok, P0, P1 = rate_feasible(grid, 0.0)
    if not ok:
        return {"loop": spec.name, "rate_bound_mps2": 0.0, "grid_step_mps": step, "certified": False}
    best = (0.0, P0, P1)
    low, high = 0.0, rate_max
    ok, P0, P1 = rate_feasible(grid, high)
    if ok:
        best, low = (high, P0, P1), high
    while high - low > tolerance * max(low, 0.1) and not ok:
        mid = 0.5 * (low + high)
        feasible, P0, P1 = rate_feasible(grid, mid)
        if feasible:
            low, best = mid, (mid, P0, P1)
        else:
            high = mid
    rate, P0, P1 = best
    return {"loop": spec.name, "rate_bound_mps2": rate, "rate_ceiling_mps2": rate_max,
            "quadratically_stable": quadratically_stable(grid), "grid_step_mps": step, "certified": True,
            "speed_range_mps": [lo, hi], "fine_grid_step_mps": step / 5,
            "fine_grid_worst_eigenvalue": check(fine, P0, P1, rate)}
