"""Linear MPC with offset-free estimation: the controller's step and its fallbacks (no rclpy).

The parts, each its own module:

* :mod:`~infante_control.mpc.settings`: :class:`MpcSettings` (one loop's tuning) and
  :class:`PlantModel` (the linear model in deviation from trim, its output maps and bounds);
* :mod:`~infante_control.mpc.formulation`: the seed's eq. (19) plus a terminal cost and soft output
  bounds as a sparse QP, and the steady-state target;
* :mod:`~infante_control.mpc.estimator`: the input-disturbance Kalman filter (offset-free tracking);
* :mod:`~infante_control.mpc.condensing`: the predicted states eliminated (``qp_form = "condensed"``,
  the default: Hu m + 1 variables, 7 for the depth loop instead of 87);
* :mod:`~infante_control.mpc.solvers`: DAQP (the default for the condensed form: exact, warm-started
  from the last working set) and OSQP (ADMM; the sparse form too) behind one interface;
* :mod:`~infante_control.mpc.step_kernels`: the step's arithmetic around the solve (numba).

Here, :func:`build_problem` folds what a (model, settings) pair fixes into an :class:`MpcProblem`
(cached per process: a scheduled MPC rebuilds on a speed grid and a campaign's runs pass through the
same few grid speeds; a rebuild costs ~20 ms), and :class:`LinearMpc` steps it: everything a step
needs before the solve is linear in ``w = [x_hat; y_meas; reference; reference_rate; u_prev]`` (the
measurement update, the origin shift of the integrator states, the target, the gradient, the row
bounds and the part of the next prior the input does not move), so it is one matrix-vector product,
then a warm-started solve, a check of the status, and the fallbacks when it is not solved.

The QP is well scaled in two ways: the slack's variable is eps / slack_scale with slack_scale =
1 / rho_1 by default, so the multiplier of ``eps >= 0`` is O(1) instead of rho_1 (1e3; unscaled,
ADMM's dual steps needed about 2 500 iterations to build it up on a cold start, and 400, the limit,
at every step for 6 s after a model update in the pulse case; a QP that rides its soft bound for
long, like the ``seed`` preset's, converges better unscaled: it sets ``slack_scale: 1``); and the
integrator states (depth, heading) are re-originated at their current estimate in each QP, so its
data are the size of the tracking error rather than of the operating point. The QP is always
feasible (holding the input and a large eps satisfy it).

References: Maciejowski, *Predictive Control with Constraints* (2002), ch. 2-3 (condensed form,
move blocking, soft constraints); Pannocchia & Rawlings, AIChE J. 49(2), 2003 (offset-free).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
from infante_core.errors import InputError

from infante_control.mpc.condensing import CondensedQp, condense
from infante_control.mpc.estimator import DisturbanceEstimator, design_estimator, initial_estimate
from infante_control.mpc.formulation import SparseQp, formulate
from infante_control.mpc.settings import QP_FORMS, QP_SOLVERS, MpcSettings, PlantModel  # noqa: F401 (re-exported)
from infante_control.mpc.solvers import QpMatrices, QpSolver, make_solver, solver_infinity
from infante_control.mpc.step_kernels import clamp_input, finish, measured_input, next_estimate, pose

#: Consecutive steps a cold start may fail, the applied input held, before the MPC gives up and asks
#: for the safe command (3 s at the tuned preset's 10 Hz).
COLD_START_STEPS = 30

#: What :func:`build_problem` derives from a (model, settings) pair, shared by every LinearMpc of the
#: process; its arrays are read-only (a write to one raises). The solver, the per-step buffers and
#: the run state (estimate, plan) are never shared.
_PROBLEM_CACHE: dict[bytes, MpcProblem] = {}
_PROBLEM_CACHE_SIZE = 64


@dataclasses.dataclass
class MpcResult:
    """One step's outcome."""

    u: np.ndarray  # applied input (deviation from trim), shape (m,)
    status: str
    solved: bool
    iterations: int
    solve_time_us: float  # update + solve, wall time
    max_slack: float
    active_constraints: int
    fallback: str = ""  # "" | "shifted_plan" | "hold" | "reinitialized" | "safe" (see LinearMpc.step)


@dataclasses.dataclass(frozen=True)
class MpcProblem:
    """Everything one (model, settings) pair fixes, folded for the step.

    ``qp`` the sparse QP; ``estimator`` its disturbance filter; ``condensed`` the condensed QP (None in
    the sparse form); ``solver_qp`` what the solver is given; ``step_matrix`` M with ``[q; l; u; A_a
    est] = M [w; 1]``; ``w_slices`` where x_hat, y_meas, reference, reference_rate and u_prev sit in
    w; ``step_sizes`` (len(w), QP variables, QP rows); ``K_est`` the corrected estimate ``K_est w``;
    ``qp_offset`` where the inputs start in the solver's solution.
    """

    model: PlantModel
    settings: MpcSettings
    qp: SparseQp
    estimator: DisturbanceEstimator
    condensed: CondensedQp | None
    solver_qp: QpMatrices
    step_matrix: np.ndarray
    w_slices: tuple[slice, ...]
    step_sizes: tuple[int, int, int]
    K_est: np.ndarray
    qp_offset: int


def _model_key(model: PlantModel, settings: MpcSettings) -> bytes:
    """A key that changes with any number of the model or any setting."""
    parts = [repr(settings).encode()]
    for field in dataclasses.fields(model):
        value = np.ascontiguousarray(getattr(model, field.name), dtype=float)
        parts += [field.name.encode(), repr(value.shape).encode(), value.tobytes()]
    return b"\0".join(parts)


def build_problem(model: PlantModel, settings: MpcSettings) -> MpcProblem:
    """The problem of ``model`` under ``settings``: the QP, the estimator, and the step's one matrix.

    The gradient and the row bounds are linear in the estimate, the reference and u_prev; so are the
    steady-state target and the measurement update. Raises :class:`InputError` when the weights or
    soft limits do not fit the model, or the disturbance model is not detectable.
    """
    qp = formulate(model, settings)
    d, rows = qp.dims, qp.rows
    est = design_estimator(d, model, settings)
    n, m, nd, ny, p, nz = d.n, d.m, d.nd, d.ny, d.p, d.nz
    na = n + nd
    # the gradient's parts: the reference, its rate, the targets (folded), u_prev
    Mq = qp.gradient_map
    T = qp.targets
    Mq_r, Mq_rate = Mq[:, :ny], Mq[:, ny:2 * ny]
    Mq_target, Mq_u = Mq[:, 2 * ny:2 * ny + n + m], Mq[:, 2 * ny + n + m:]
    Q_r = Mq_r + Mq_target @ T.T_r
    Q_rate = Mq_rate + Mq_target @ T.T_rate
    Q_est = np.hstack([np.zeros((nz, n)), Mq_target @ T.T_d])
    dyn_bounds = np.zeros((n * d.hp, na))  # dynamics rows' bound: A x0 on the first block, Bd d on all
    dyn_bounds[:n, :n] = d.Ad
    dyn_bounds[:, n:] = np.tile(d.Bdd, (d.hp, 1))
    # the solver's QP: its bounds clipped to the solver's infinity
    infinity = solver_infinity(settings.solver)
    l0, u0 = np.clip(qp.l0, -infinity, infinity), np.clip(qp.u0, -infinity, infinity)
    condensed = None
    if settings.qp_form == "condensed":
        condensed = condense(qp)
        rb = rows.box
        solver_qp = QpMatrices(condensed.P_pattern, condensed.P_values, condensed.A_pattern, condensed.A_values,
                               nz - d.nx, rows.count - rb, l0[rb:].copy(), u0[rb:].copy(), 0)
        qp_offset = 0
    else:
        solver_qp = QpMatrices(qp.P_pattern, qp.P_values, rows.pattern, rows.values, nz, rows.count, l0.copy(),
                               u0.copy(), rows.box)
        qp_offset = d.nx
    # one matrix for all per-step linear algebra, on w = [x_hat; y_meas; reference; reference_rate; u_prev]
    widths = (na, p, ny, ny, m)
    offsets = np.cumsum((0,) + widths)
    w_slices = tuple(slice(int(a), int(b)) for a, b in zip(offsets[:-1], offsets[1:]))
    nw = int(offsets[-1])
    sx, sy, sr, srr, su = w_slices

    def pick(sl: slice, size: int) -> np.ndarray:
        block = np.zeros((size, nw))
        block[:, sl] = np.eye(size)
        return block

    K_est = np.zeros((na, nw))
    K_est[:, sx] = est.E_prior
    K_est[:, sy] = est.L
    origin_states = qp.origin_states
    origin = np.zeros((na, na))
    origin[origin_states, origin_states] = 1.0
    K_qp = (np.eye(na) - origin) @ K_est  # the estimate with the integrator states at 0
    K_ref = pick(sr, ny) - model.C_y[:, origin_states] @ K_est[origin_states]
    Mq_w = Q_r @ K_ref + Q_est @ K_qp + Mq_u @ pick(su, m) + Q_rate @ pick(srr, ny)
    q0 = np.zeros(nz)
    q0[-1] = qp.q_eps
    M_bounds = np.zeros((rows.count, nw))
    M_bounds[:rows.box] = dyn_bounds @ K_qp
    M_bounds[rows.rate:rows.rate + m] = pick(su, m)
    M_next = est.Aa @ K_est
    if condensed is not None:  # q_v = T'(q + P G b), rows: l - A_rest G b (b: dynamics rows)
        rb = rows.box
        M_dyn = M_bounds[:rb]
        Mq_w = condensed.T.T @ (Mq_w + condensed.P_full @ condensed.G @ M_dyn)
        q0 = condensed.T.T @ q0
        M_bounds = M_bounds[rb:] - condensed.A_rest @ condensed.G @ M_dyn
        l0, u0 = l0[rb:], u0[rb:]
    nv, nr = Mq_w.shape[0], M_bounds.shape[0]
    # the constant part is the last column, against a 1 at the end of w
    constant = np.concatenate([q0, l0, u0, np.zeros(na)])
    step_matrix = np.ascontiguousarray(np.column_stack([np.vstack([Mq_w, M_bounds, M_bounds, M_next]), constant]))
    problem = MpcProblem(model, settings, qp, est, condensed, solver_qp, step_matrix, w_slices, (nw, nv, nr), K_est,
                         qp_offset)
    _freeze(problem)
    return problem


def _freeze(value) -> None:
    """Every array the problem made read-only (shared: a write is a bug); the caller's model is left as it is."""
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif isinstance(value, (PlantModel, MpcSettings)):
        return
    elif dataclasses.is_dataclass(value):
        for field in dataclasses.fields(value):
            _freeze(getattr(value, field.name))
    elif isinstance(value, tuple):
        for item in value:
            _freeze(item)


class LinearMpc:
    """Linear MPC with input-disturbance estimation (see the module docstring).

    Parameters
    ----------
    model : PlantModel
    settings : MpcSettings

    Attributes
    ----------
    problem : MpcProblem
        What the current model fixes (read-only).
    solver : QpSolver
        The QP solver (``settings.solver``).
    plan : array, shape (Hu, m), or None
        The last solved plan's inputs.
    """

    def __init__(self, model: PlantModel, settings: MpcSettings):
        self.settings = settings
        self.solver: QpSolver = make_solver(settings)
        self.set_model(model)
        self.reset()
        self.cold_starts_failed = 0  # consecutive steps whose cold start was not solved either

    # ------------------------------------------------------------------ model-dependent matrices
    def set_model(self, model: PlantModel) -> None:
        """Take a new model (the speed moved): its problem (from the cache, or built), installed in the solver.

        The solver is set up on the first model; later models of the same dimensions write their
        values in place.

        Raises
        ------
        InputError
            When the weights or soft limits do not fit the model, the disturbance model is not
            detectable, or a model update would change the QP's sparsity pattern.
        """
        key = _model_key(model, self.settings)
        problem = _PROBLEM_CACHE.get(key)
        if problem is None:
            problem = build_problem(model, self.settings)
            if len(_PROBLEM_CACHE) >= _PROBLEM_CACHE_SIZE:
                _PROBLEM_CACHE.pop(next(iter(_PROBLEM_CACHE)))
            _PROBLEM_CACHE[key] = problem
        self.solver.install(problem.solver_qp)
        self._use(problem)

    def _use(self, problem: MpcProblem) -> None:
        """What the step reads, as attributes of its own (one lookup each), and the per-step buffers."""
        self.problem = problem
        d, est = problem.qp.dims, problem.estimator
        self.model, self.Ad, self.Bd, self.Bdd = problem.model, d.Ad, d.Bd, d.Bdd
        self.Aa, self.Ba, self.L = est.Aa, est.Ba, est.L
        self.n, self.m, self.nd, self.ny, self.ns, self.p = d.n, d.m, d.nd, d.ny, d.ns, d.p
        self._hp, self._hu, self._slack_scale = d.hp, d.hu, d.slack_scale
        self._M_step, self._K_est, self._qp_offset = problem.step_matrix, problem.K_est, problem.qp_offset
        model = problem.model
        self._u_lo, self._u_hi, self._du_max = model.u_min, model.u_max, model.du_max
        nw, nv, nr = problem.step_sizes
        self._w = np.zeros(nw + 1)
        self._w[-1] = 1.0
        self._data = np.zeros(self._M_step.shape[0])
        data = self._data
        self._data_q, self._data_l = data[:nv], data[nv:nv + nr]
        self._data_u, self._data_next = data[nv + nr:nv + 2 * nr], data[nv + 2 * nr:]
        self._zero_rate = np.zeros(self.ny)

    # ------------------------------------------------------------------ run time
    def predicted_outputs(self) -> np.ndarray | None:
        """The controlled outputs the last solved plan predicts, y_1 .. y_Hp (rows, ``C_y``'s order).

        From that step's corrected estimate [x; d], the plan's inputs (the last held after Hu)
        and the disturbance estimate, on the prediction model. None before the first solve.
        Costs Hp small matrix products: call it when a viewer wants it, not every step.
        """
        if self.plan is None or getattr(self, "_plan_start", None) is None:
            return None
        x = self._K_est @ self._plan_start
        C = np.hstack([self.model.C_y, np.zeros((self.ny, self.nd))])
        out = np.empty((self._hp, self.ny))
        for k in range(self._hp):
            x = self.Aa @ x + self.Ba @ self.plan[min(k, self._hu - 1)]
            out[k] = C @ x
        return out

    def reset(self) -> None:
        """Forget the estimate, the last plan and the warm start (the next step starts cold)."""
        self.x_hat = np.zeros(self.n + self.nd)  # a priori estimate of [x; d]
        self._plan_start = None
        self.initialized = False
        self.u_prev = np.zeros(self.m)
        self.plan: np.ndarray | None = None
        self.plan_index = 0

    def step(self, y_meas: np.ndarray, reference: np.ndarray, reference_rate: np.ndarray | None = None,
             u_applied: np.ndarray | None = None) -> MpcResult:
        """One control step from a measurement (deviation from trim) to the input to apply now.

        Parameters
        ----------
        y_meas : array, shape (p,)
            Measured outputs, deviation from trim.
        reference : array, shape (ny,)
            Controlled-output reference now.
        reference_rate : array, shape (ny,), optional
            Its rate over the horizon (a ramp reference) [units/s].
        u_applied : array, shape (m,), optional
            The inputs actually applied over the last period (measured actuator positions,
            deviation from trim). They replace the controller's own last command in the
            estimator's prediction and as the previous input of the rate constraint and cost,
            so that an override or a stuck actuator is seen instead of assumed away; clipped to
            the input box (no actuator goes beyond it), ignored when not finite.

        Returns
        -------
        MpcResult
            The input; ``fallback`` says what was applied when the QP was not solved:
            ``shifted_plan`` (the last plan, at most ``control_horizon - 1`` steps), then
            ``reinitialized`` (a cold start from the measurement: its solution, or the applied
            input held while it is not solved, for at most :data:`COLD_START_STEPS` steps), then
            ``safe`` (no solution: the caller must apply its safe command).
        """
        start = time.perf_counter()
        y_meas = np.asarray(y_meas, dtype=float)
        reference = np.asarray(reference, dtype=float)
        if reference_rate is not None:
            reference_rate = np.asarray(reference_rate, dtype=float)
        if (y_meas.shape != (self.p,) or reference.shape != (self.ny,)
                or (reference_rate is not None and reference_rate.shape != (self.ny,))):
            raise InputError(f"LinearMpc.step: y_meas, reference and reference_rate must have {self.p}, {self.ny} "
                             f"and {self.ny} entries, got shapes {y_meas.shape}, {reference.shape}, "
                             f"{None if reference_rate is None else reference_rate.shape}")
        if not self.initialized:
            # start the estimate at the first measurement (unmeasured states 0, no disturbance)
            self.x_hat = initial_estimate(self.model, self.nd, y_meas)
            self.initialized = True
        if u_applied is not None and self.plan is not None:
            u_applied = np.asarray(u_applied, dtype=float)
            if u_applied.shape == self.u_prev.shape:  # not finite: ignored (the kernel's third value)
                self.x_hat, self.u_prev, _ = measured_input(u_applied, self.u_prev, self.x_hat, self.Ba,
                                                            self._u_lo, self._u_hi)
        result = self._solve_step(y_meas, reference, reference_rate, start)
        if result.solved:
            self.cold_starts_failed = 0
            return result
        if result.fallback == "shifted_plan":
            return result
        # The plan is used up: a cold start from the measurement (estimate, warm start and plan
        # reset), tried at every step for COLD_START_STEPS steps while the applied input holds.
        u_prev = self.u_prev.copy()
        self.reset()
        self.u_prev = u_prev
        self.x_hat = initial_estimate(self.model, self.nd, y_meas)
        self.initialized = True
        retry = self._solve_step(y_meas, reference, reference_rate, start)
        if retry.solved:
            self.cold_starts_failed = 0
            return dataclasses.replace(retry, fallback="reinitialized", status=f"{result.status}; cold start solved")
        self.cold_starts_failed += 1
        self.u_prev = u_prev
        if self.cold_starts_failed <= COLD_START_STEPS:
            held = clamp_input(u_prev, u_prev, self._u_lo, self._u_hi, self._du_max)
            return dataclasses.replace(retry, u=held, fallback="reinitialized",
                                       status=f"{result.status}; cold start {self.cold_starts_failed} of "
                                              f"{COLD_START_STEPS} not solved ({retry.status}), input held")
        return dataclasses.replace(retry, fallback="safe",
                                   status=f"{result.status}; {COLD_START_STEPS} cold starts in a row not solved")

    def _solve_step(self, y_meas: np.ndarray, reference: np.ndarray, reference_rate: np.ndarray | None,
                    start: float) -> MpcResult:
        """Pose and solve this step's QP; apply the plan, or the shifted plan, or hold."""
        w = self._w
        rate = self._zero_rate if reference_rate is None else reference_rate
        pose(self._M_step, w, self.x_hat, y_meas, reference, rate, self.u_prev, self._data)  # q, l, u, A_a est
        outcome = self.solver.solve(self._data_q, self._data_l, self._data_u, self.plan is None)
        status = outcome.status
        if outcome.solved:
            code, plan, u, slack, act, x_next = finish(
                outcome.x, outcome.duals, self._qp_offset, self._hu, self.m, self._slack_scale, self.u_prev,
                self._u_lo, self._u_hi, self._du_max, self._data_next, self.Ba)
            if code == 0:
                self.plan, self.plan_index = plan, 0
                self._plan_start = w[:-1].copy()  # what the plan was made from (its estimate: K_est w)
                self.x_hat, self.u_prev = x_next, u
                return MpcResult(u=u, status=status, solved=True, iterations=outcome.iterations,
                                 solve_time_us=(time.perf_counter() - start) * 1e6, max_slack=slack,
                                 active_constraints=act, fallback="")
            status = "solved, but not finite"
        if self.plan is not None and self.plan_index + 1 < self._hu:
            self.plan_index += 1
            u, fallback = self.plan[self.plan_index], "shifted_plan"
        else:
            u, fallback = self.u_prev, "hold"
        u = clamp_input(u, self.u_prev, self._u_lo, self._u_hi, self._du_max)
        if not math.isfinite(float(u.sum())):
            u, fallback = clamp_input(self.u_prev, self.u_prev, self._u_lo, self._u_hi, self._du_max), "hold"
        self.x_hat = next_estimate(self._data_next, self.Ba, u)
        self.u_prev = u
        return MpcResult(u=u, status=status, solved=False, iterations=outcome.iterations,
                         solve_time_us=(time.perf_counter() - start) * 1e6, max_slack=math.nan,
                         active_constraints=0, fallback=fallback)
