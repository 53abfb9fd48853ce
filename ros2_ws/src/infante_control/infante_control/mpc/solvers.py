"""The MPC's QP solvers behind one interface: DAQP (dense, dual active set) and OSQP (sparse ADMM).

A :class:`QpSolver` is given a QP's fixed matrices once per model (:meth:`QpSolver.install`: set up
on the first, values written in place on a model update of the same pattern) and solves it per
step from its gradient and row bounds (:meth:`QpSolver.solve`, warm-started; ``cold`` for the
first step after a reset, with ten times the iterations). The controller
(:class:`~infante_control.mpc.linear_mpc.LinearMpc`) reaches its solver only through these two
calls. Why these two: DAQP (Arnstrom, Bemporad & Axehill, IEEE TAC 67(8), 2022) solves the small
dense condensed QP exactly and warm-starts from the last working set (1-2 iterations a step);
OSQP (Stellato et al., Math. Prog. Comp. 12, 2020) takes the sparse form too, to a tolerance.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import daqp
import numpy as np
import osqp
import scipy.sparse as sp
from infante_core.errors import InputError

from infante_control.mpc.settings import MpcSettings

#: DAQP's exit flags (its documentation's names) as the status a step reports.
DAQP_STATUS = {1: "solved", 2: "solved (soft constraints violated)", -1: "primal infeasible",
               -2: "cycling detected", -3: "unbounded", -4: "iteration limit reached", -5: "nonconvex",
               -6: "initial working set overdetermined"}
#: A bound at or beyond this is no bound, for DAQP (its DAQP_INF).
DAQP_INFINITY = 1e30


@dataclasses.dataclass(frozen=True)
class QpMatrices:
    """A QP's fixed part: ``0.5 v' H v + q' v`` s.t. ``l <= A v <= u``.

    ``P_pattern``/``P_values``: H's upper triangle; ``A_pattern``/``A_values``: the rows; both on
    fixed patterns. ``n_vars`` and ``n_rows`` its size; ``l0``/``u0`` the rows' bounds before any
    step's (the solver starts from them); ``dual_offset``: where the inequality rows' multipliers
    start in the solver's dual vector (after the dynamics rows of the sparse form).
    """

    P_pattern: list[tuple[int, int]]
    P_values: np.ndarray
    A_pattern: list[tuple[int, int]]
    A_values: np.ndarray
    n_vars: int
    n_rows: int
    l0: np.ndarray
    u0: np.ndarray
    dual_offset: int


class SolveResult(NamedTuple):
    """One solve: the solution, the inequality rows' multipliers, the status, and whether it is solved."""

    x: np.ndarray
    duals: np.ndarray
    status: str
    solved: bool
    iterations: int


class QpSolver:
    """The interface (see the module docstring)."""

    name = ""

    def install(self, qp: QpMatrices) -> None:  # pragma: no cover - the interface
        """Set up on the first QP; write a later QP's values in place (InputError if its pattern differs)."""
        raise NotImplementedError

    def solve(self, q: np.ndarray, l: np.ndarray, u: np.ndarray, cold: bool) -> SolveResult:  # pragma: no cover
        """Solve with this step's gradient and bounds (warm-started unless ``cold``)."""
        raise NotImplementedError


@functools.cache
def _osqp_infinity() -> float:
    return float(osqp.OSQP().constant("OSQP_INFTY"))


def solver_infinity(name: str) -> float:
    """The bound beyond which solver ``name`` sees no bound (the QP's bounds are clipped to it)."""
    return DAQP_INFINITY if name == "daqp" else _osqp_infinity()


def make_solver(settings: MpcSettings) -> QpSolver:
    """The solver ``settings.solver`` names, unset (its :meth:`QpSolver.install` comes next)."""
    return DaqpSolver(settings) if settings.solver == "daqp" else OsqpSolver(settings)


class DaqpSolver(QpSolver):
    """DAQP on the dense condensed QP: set up on the first model, its H and A replaced on a model update.

    It solves each QP exactly (to its 1e-6 primal tolerance, instead of ADMM's 1e-3 here), and its
    model keeps the last working set, so a warm-started step takes 1-2 iterations. A cold solve
    starts from an empty working set.
    """

    name = "daqp"

    def __init__(self, settings: MpcSettings):
        self.settings = settings
        self._model: daqp.Model | None = None
        self._patterns = None
        self.dense: tuple[np.ndarray, np.ndarray] | None = None  # (H, A) as DAQP is given them

    def install(self, qp: QpMatrices) -> None:
        """See :meth:`QpSolver.install`."""
        nv = qp.n_vars
        H_upper = np.zeros((nv, nv))
        for (r, c), v in zip(qp.P_pattern, qp.P_values):
            H_upper[r, c] = v
        H = H_upper + np.triu(H_upper, 1).T
        A = np.zeros((qp.n_rows, nv))
        for (r, c), v in zip(qp.A_pattern, qp.A_values):
            A[r, c] = v
        self.dense = (H, A)
        if self._model is None:
            self._patterns = (qp.P_pattern, qp.A_pattern)
            self._model = daqp.Model()
            flag, _ = self._model.setup(H, np.zeros(nv), A, qp.u0.copy(), qp.l0.copy())
            if flag < 0:
                raise InputError(f"DAQP could not set the QP up: {DAQP_STATUS.get(flag, flag)} (exit flag {flag})")
            self._model.settings = {"iter_limit": self.settings.max_iterations}
            self._cold_sense = np.zeros(qp.n_rows, dtype=np.int32)  # no constraint in the working set
            return
        if (qp.P_pattern, qp.A_pattern) != self._patterns:
            raise InputError("model update changed the QP's sparsity pattern (dimensions differ)")
        flag = self._model.update(H=H, A=A)
        if flag < 0:
            raise InputError(f"DAQP could not take the new model: exit flag {flag}")

    def solve(self, q: np.ndarray, l: np.ndarray, u: np.ndarray, cold: bool) -> SolveResult:
        """See :meth:`QpSolver.solve`; a cold solve has an empty working set and 10x the iterations."""
        d = self._model
        if cold:
            d.update(f=q, bupper=u, blower=l, sense=self._cold_sense)
            d.settings = {"iter_limit": 10 * self.settings.max_iterations}
            try:
                x, _, flag, info = d.solve()
            finally:
                d.settings = {"iter_limit": self.settings.max_iterations}
        else:
            d.update(f=q, bupper=u, blower=l)
            x, _, flag, info = d.solve()
        return SolveResult(x, info["lam"], DAQP_STATUS.get(flag, f"DAQP exit flag {flag}"), flag == 1,
                           info["iterations"])


class OsqpSolver(QpSolver):
    """OSQP (ADMM to ``solver_eps_*``) on either QP form; its matrices are updated in place on a model update."""

    name = "osqp"

    def __init__(self, settings: MpcSettings):
        self.settings = settings
        self._solver: osqp.OSQP | None = None

    def install(self, qp: QpMatrices) -> None:
        """See :meth:`QpSolver.install`."""
        s, nv = self.settings, qp.n_vars
        self._dual_offset = qp.dual_offset
        if self._solver is None:
            self._P_csc, self._P_perm = pattern_csc(qp.P_pattern, qp.P_values, (nv, nv))
            self._A_csc, self._A_perm = pattern_csc(qp.A_pattern, qp.A_values, (qp.n_rows, nv))
            self._patterns = (qp.P_pattern, qp.A_pattern)
            self._solver = osqp.OSQP()
            self._solver.setup(P=self._P_csc, q=np.zeros(nv), A=self._A_csc, l=qp.l0.copy(), u=qp.u0.copy(),
                               verbose=False, warm_starting=True, polishing=False, eps_abs=s.solver_eps_abs,
                               eps_rel=s.solver_eps_rel, max_iter=s.max_iterations, check_termination=5,
                               adaptive_rho=True)
            # The extension object behind osqp.OSQP: the same solver and data, without the
            # wrapper's per-call bookkeeping (a result namespace, a deprecation warning, bound
            # clipping), which cost about twice the solve itself on this problem size.
            self._ext = self._solver._solver
            self._solved_value = osqp.SolverStatus.OSQP_SOLVED
            return
        if (qp.P_pattern, qp.A_pattern) != self._patterns:
            raise InputError("model update changed the QP's sparsity pattern (dimensions differ)")
        self._A_csc.data[:] = qp.A_values[self._A_perm]
        self._P_csc.data[:] = qp.P_values[self._P_perm]
        self._solver.update(Px=self._P_csc.data, Ax=self._A_csc.data)

    def solve(self, q: np.ndarray, l: np.ndarray, u: np.ndarray, cold: bool) -> SolveResult:
        """See :meth:`QpSolver.solve`; a cold solve (no warm start yet) may take 10x the iterations."""
        ext = self._ext
        ext.update_data_vec(q=q, l=l, u=u)
        if cold:
            self._solver.update_settings(max_iter=10 * self.settings.max_iterations)
            ext.solve()
            self._solver.update_settings(max_iter=self.settings.max_iterations)
        else:
            ext.solve()
        info = ext.info
        solution = ext.solution
        return SolveResult(solution.x, solution.y[self._dual_offset:], info.status,
                           info.status_val == self._solved_value, info.iter)


def pattern_csc(pattern: list[tuple[int, int]], values: np.ndarray, shape: tuple[int, int]):
    """A CSC matrix holding exactly ``pattern`` (explicit zeros kept), and its permutation.

    The permutation maps pattern order to CSC storage order, so that later values can be
    written in place.
    """
    rows = np.array([r for r, _ in pattern])
    cols = np.array([c for _, c in pattern])
    tags = np.arange(1, len(pattern) + 1, dtype=float)
    tagged = sp.csc_matrix((tags, (rows, cols)), shape=shape)
    tagged.sort_indices()
    perm = tagged.data.astype(int) - 1
    matrix = sp.csc_matrix((values[perm], tagged.indices.copy(), tagged.indptr.copy()), shape=shape)
    return matrix, perm
