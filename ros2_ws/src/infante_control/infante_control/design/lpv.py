"""Stability of the scheduled loop while the speed changes: a parameter-dependent Lyapunov function.

Design time (cvxpy + Clarabel), no rclpy. Frozen-speed stability at every speed (the fine-grid
check of the bank) does not guarantee stability while the speed varies; a Lyapunov function
that depends on the speed does, for a bounded rate of change (Wu, Yang, Packard & Becker, Int.
J. Robust Nonlinear Control 6, 1996; Apkarian & Adams, IEEE TCST 6(1), 1998).

The loop is the interpolated closed loop ``x' = A(U) x`` (plant linearized at U with the fin
lag, the controller with the gain and filter interpolated at U; see
:func:`infante_control.design.analysis.frozen_loop`). With

    P(U) = P0 + (U - U_mid) P1     (affine in the speed U [m/s])

V = x' P(U) x decreases along every trajectory with U(t) in [U_lo, U_hi] and ``|U'|`` <= nu if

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
from infante_control.design.analysis import discrete_closed_loop, frozen_loop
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


def _affine_lyapunov(matrices: dict[float, np.ndarray], decrease) -> tuple[bool, np.ndarray | None, np.ndarray | None]:
    """Search P(U) = P0 + (U - U_mid) P1 >= I with ``decrease(A, P, P1)`` (a list of constraints) at every U."""
    speeds = sorted(matrices)
    n = matrices[speeds[0]].shape[0]
    mid = 0.5 * (speeds[0] + speeds[-1])
    P0 = cp.Variable((n, n), symmetric=True)
    P1 = cp.Variable((n, n), symmetric=True)
    cons = []
    for u in speeds:
        P = P0 + (u - mid) * P1
        cons += [P >> np.eye(n)] + decrease(matrices[u], P, P1)
    problem = cp.Problem(cp.Minimize(0), cons)
    try:
        problem.solve(solver=SOLVER)
    except cp.error.SolverError:
        return False, None, None
    if problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return False, None, None
    return True, P0.value, P1.value


def rate_feasible(matrices: dict[float, np.ndarray], rate: float) -> tuple[bool, np.ndarray | None, np.ndarray | None]:
    """Whether an affine P(U) certifies the family ``{U: A(U)}`` for ``|U'|`` <= ``rate``; and (P0, P1)."""
    def decrease(A, P, P1):
        eye = np.eye(A.shape[0])
        return [_sym(A.T @ P + P @ A + sign * rate * P1) << -MARGIN * eye for sign in (-1.0, 1.0)]

    return _affine_lyapunov(matrices, decrease)


def _sym(m):
    return (m + m.T) / 2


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
    """The largest ``|dU/dt|`` [m/s^2] certified for the loop over its bank's speed range, by bisection.

    Returns ``rate_bound_mps2`` (0 when not even a frozen-speed P(U) is found; ``rate_max`` when
    the ceiling itself is certified), whether the family is quadratically stable, the grids,
    and the fine-grid check of the certificate at that rate (its worst eigenvalue, < 0 holds).
    """
    lo, hi = points[0]["speed"], points[-1]["speed"]
    grid = {float(u): closed_loop_matrix(family, spec, points, float(u))
            for u in np.round(np.arange(lo, hi + 1e-9, step), 6)}
    fine = {float(u): closed_loop_matrix(family, spec, points, float(u))
            for u in np.round(np.arange(lo, hi + 1e-9, step / 5), 6)}
    low, high = 0.0, rate_max
    ok, P0, P1 = rate_feasible(grid, high)
    if ok:  # the ceiling holds (and so does every rate below it, 0 included: the mean of +/- the ceiling)
        best, low = (high, P0, P1), high
    else:
        frozen, P0, P1 = rate_feasible(grid, 0.0)
        if not frozen:
            return {"loop": spec.name, "rate_bound_mps2": 0.0, "grid_step_mps": step, "certified": False}
        best = (0.0, P0, P1)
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


# ---------------------------------------------------------------------- the loop as flown (discrete time)
def discrete_matrices(family: PlantFamily, spec: LoopSpec, points: list[dict], speeds, sample_time_s: float = 0.1
                      ) -> dict[float, np.ndarray]:
    """A_d(U): the sampled closed loop as flown at each speed in ``speeds`` [m/s].

    See :func:`infante_control.design.analysis.discrete_closed_loop`: the node's own controller
    matrices, the plant with its fin lag under ZOH.
    """
    return {float(u): discrete_closed_loop(spec, points, family, float(u), sample_time_s) for u in speeds}


def discrete_rate_feasible(matrices: dict[float, np.ndarray], step_mps: float
                           ) -> tuple[bool, np.ndarray | None, np.ndarray | None]:
    """Whether an affine P(U) = P0 + (U - U_mid) P1 certifies x(k+1) = A_d(U_k) x(k) for ``|dU|`` <= ``step_mps``.

    dU = U_{k+1} - U_k, the change of the scheduled speed in one sample [m/s].

    V(k) = x(k)' P(U_k) x(k) decreases at every sample if, for every U and both signs,

        A_d(U)' P(U + d) A_d(U) - P(U) < 0,   d = +/- step_mps,   P(U) > 0

    (affine in d, so the two ends cover every change in between), written as the LMI
    ``[[P(U), A' Q], [Q A, Q]] > 0`` with Q = P(U + d). Returns (feasible, P0, P1).
    """
    def decrease(A, P, P1):
        out = []
        for d in ((-step_mps, step_mps) if step_mps > 0 else (0.0,)):
            Q = P + d * P1
            out.append(_sym(cp.bmat([[P, A.T @ Q], [Q @ A, Q]])) >> MARGIN * np.eye(2 * A.shape[0]))
        return out

    return _affine_lyapunov(matrices, decrease)


def discrete_check(matrices: dict[float, np.ndarray], P0: np.ndarray, P1: np.ndarray, step_mps: float,
                   mid: float) -> float:
    """Worst (largest) eigenvalue of A' P(U + d) A - P(U) over ``matrices`` and d = +/- ``step_mps``.

    Negative: the certificate holds on these matrices; +inf if some P(U) is not positive definite.
    ``mid`` is the certificate's own U_mid (the design grid's, not this grid's).
    """
    worst = -math.inf
    for u, A in sorted(matrices.items()):
        P = P0 + (u - mid) * P1
        if np.min(np.linalg.eigvalsh(_sym(P))) <= 0:
            return math.inf
        for d in (-step_mps, step_mps):
            Q = P + d * P1
            if np.min(np.linalg.eigvalsh(_sym(Q))) <= 0:
                return math.inf
            worst = max(worst, float(np.max(np.linalg.eigvalsh(_sym(A.T @ Q @ A - P)))))
    return worst


def discrete_certificate(grid: dict[float, np.ndarray], fine: dict[float, np.ndarray], rate_mps2: float, mid: float,
                         sample_time_s: float = 0.1, headroom=(1.0, 2.0, 4.0)):
    """A certificate of the sampled loop for ``|dU/dt|`` <= ``rate_mps2`` that holds on the ``fine`` grid too.

    The LMIs are solved on ``grid`` at ``rate_mps2`` times each ``headroom`` factor in turn (a
    certificate for a larger change per sample covers every smaller one: the decrease is affine in
    d); the first solution whose decrease holds at every speed of ``fine`` at ``rate_mps2`` is
    returned as (P0, P1, the rate it was solved at, the fine grid's worst eigenvalue). A solution at
    the edge of feasibility on the grid can fail between its speeds; one solved with room does not.
    None when no factor gives one.
    """
    for factor in headroom:
        ok, P0, P1 = discrete_rate_feasible(grid, rate_mps2 * factor * sample_time_s)
        if not ok:
            return None
        worst = discrete_check(fine, P0, P1, rate_mps2 * sample_time_s, mid)
        if worst < 0:
            return P0, P1, rate_mps2 * factor, worst
    return None


def scheduling_rate_limit_mps2(speed_range: tuple[float, float], filter_time_constant_s: float) -> float:
    """The fastest the scheduled speed can change [m/s^2], whatever the speed log reads.

    The autopilot clips the measured speed to the bank's range [lo, hi] and low-passes it,
    U_f(k+1) = U_f(k) + (Ts / T_f) (U_m(k) - U_f(k)), so ``|U_f(k+1) - U_f(k)|`` <= (Ts / T_f) (hi - lo)
    per sample: a rate of (hi - lo) / T_f.

    >>> scheduling_rate_limit_mps2((1.0, 2.5), 2.0)
    0.75
    """
    return (speed_range[1] - speed_range[0]) / filter_time_constant_s


def discrete_rate_bound(family: PlantFamily, spec: LoopSpec, points: list[dict], sample_time_s: float = 0.1,
                        step: float = 0.05, fine_step: float = 0.005, rate_max: float = 100.0,
                        tolerance: float = 0.05, required_rate_mps2: float | None = None) -> dict:
    """The largest ``|dU/dt|`` [m/s^2] certified for the sampled loop as flown, by bisection.

    The LMIs of :func:`discrete_rate_feasible` on a ``step`` grid; the certificate found is then
    checked on a ``fine_step`` grid (the plant linearized at each of those speeds, the node's
    controller matrix there), which is the claim: ``fine_grid_worst_eigenvalue`` < 0. When
    ``required_rate_mps2`` is given (the rate the speed filter allows, see
    :func:`scheduling_rate_limit_mps2`), ``covers_required`` says whether the bound reaches it.
    """
    lo, hi = points[0]["speed"], points[-1]["speed"]
    mid = 0.5 * (lo + hi)
    grid = discrete_matrices(family, spec, points, np.round(np.arange(lo, hi + 1e-9, step), 6), sample_time_s)
    fine = discrete_matrices(family, spec, points, np.round(np.arange(lo, hi + 1e-9, fine_step), 6), sample_time_s)
    out = {"loop": spec.name, "sample_time_s": sample_time_s, "grid_step_mps": step, "fine_grid_step_mps": fine_step,
           "speed_range_mps": [lo, hi], "rate_ceiling_mps2": rate_max, "required_rate_mps2": required_rate_mps2}
    best = None
    low, high = 0.0, rate_max
    if required_rate_mps2:  # the rate that matters first: the bisection then starts above or below it
        ok, P0, P1 = discrete_rate_feasible(grid, required_rate_mps2 * sample_time_s)
        if ok:
            best, low = (required_rate_mps2, P0, P1), required_rate_mps2
        else:
            high = required_rate_mps2
    if best is None:  # no rate certified yet: is there a frozen-speed certificate at all?
        # (a certificate at a rate r > 0 is one at 0 too: the decrease at dU = 0 is the mean of those at +/- r)
        ok, P0, P1 = discrete_rate_feasible(grid, 0.0)
        if not ok:
            return {**out, "rate_bound_mps2": 0.0, "certified": False, "ceiling_certified": False,
                    "covers_required": False, "fine_grid_worst_eigenvalue": math.inf}
        best = (0.0, P0, P1)
    ok = low >= high  # the required rate was the ceiling and it holds: nothing above it is asked
    if not ok:
        ok, P0, P1 = discrete_rate_feasible(grid, high * sample_time_s)
        if ok:
            best, low = (high, P0, P1), high
    while not ok and high - low > tolerance * max(low, 0.1):
        trial = 0.5 * (low + high)
        feasible, P0, P1 = discrete_rate_feasible(grid, trial * sample_time_s)
        if feasible:
            low, best = trial, (trial, P0, P1)
        else:
            high = trial
    rate, P0, P1 = best
    fine_worst = discrete_check(fine, P0, P1, rate * sample_time_s, mid)
    if fine_worst >= 0:  # a solution at the edge of feasibility: one solved with room may hold between grid speeds
        found = discrete_certificate(grid, fine, rate, mid, sample_time_s, headroom=(2.0, 4.0))
        fine_worst = found[3] if found is not None else fine_worst
    # a certificate that fails between grid speeds is no certificate: step down until the fine grid holds
    while fine_worst >= 0 and rate > 0:
        rate = rate * 0.9 if rate > 0.05 else 0.0
        found = discrete_certificate(grid, fine, rate, mid, sample_time_s,
                                     headroom=(1.0, 2.0, 4.0) if rate > 0 else (1.0,))  # (0 x anything is 0)
        fine_worst = found[3] if found is not None else math.inf
    certified = fine_worst < 0
    return {**out, "rate_bound_mps2": rate if certified else 0.0, "certified": certified,
            "ceiling_certified": bool(certified and rate >= rate_max),  # the bisection's ceiling held
            "fine_grid_worst_eigenvalue": fine_worst,
            "covers_required": bool(certified and required_rate_mps2 is not None and rate >= required_rate_mps2)}


def periodic_speed_radius(family: PlantFamily, spec: LoopSpec, points: list[dict], period_samples: int,
                          speed_range: tuple[float, float] | None = None, sample_time_s: float = 0.1) -> float:
    """Per-sample spectral radius of the sampled loop while the scheduled speed runs a triangle wave.

    The speed goes from the range's low end to its high end and back in ``period_samples``
    samples (rate 2 (hi - lo) / (period Ts)); the loop is periodic and its growth per sample is
    rho(A_d(U_N) ... A_d(U_1)) ** (1 / N). Above 1 the loop diverges: a counter-example to any
    rate bound above that rate.
    """
    lo, hi = speed_range or (points[0]["speed"], points[-1]["speed"])
    n = period_samples
    phase = np.arange(n) / n
    speeds = lo + (hi - lo) * (1.0 - np.abs(2.0 * phase - 1.0))
    product = None
    for u in speeds:
        A = discrete_closed_loop(spec, points, family, float(u), sample_time_s)
        product = A if product is None else A @ product
    return float(np.max(np.abs(np.linalg.eigvals(product))) ** (1.0 / n))


def slowest_destabilizing_triangle(family: PlantFamily, spec: LoopSpec, points: list[dict],
                                   sample_time_s: float = 0.1, periods=range(2, 61)) -> dict:
    """The lowest rate [m/s^2] of a full-range speed triangle (of the ``periods`` tried) that the loop does not survive.

    None when every period tried is stable. The rate of a period of N samples is
    2 (hi - lo) / (N Ts).
    """
    lo, hi = points[0]["speed"], points[-1]["speed"]
    found = None
    radii = {}
    for n in periods:
        rho = periodic_speed_radius(family, spec, points, int(n), (lo, hi), sample_time_s)
        radii[int(n)] = rho
        if rho >= 1.0:
            rate = 2.0 * (hi - lo) / (n * sample_time_s)
            if found is None or rate < found["rate_mps2"]:
                found = {"period_samples": int(n), "rate_mps2": rate, "radius_per_sample": rho}
    return {"slowest_unstable": found, "radius_by_period": radii}
