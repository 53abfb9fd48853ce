"""Linear MPC, condensed (DAQP or OSQP) or sparse (OSQP), with offset-free estimation (no rclpy).

Problem (the seed's eq. 19 plus a terminal cost and soft output bounds), at each sample::

    min  sum_{k=1..Hp} |W_y (y_k - r_k)|^2 + sum_{k=0..Hp-1} |W_u (u_k - u_t)|^2 + |W_du du_k|^2
         + (x_Hp - x_s)' P (x_Hp - x_s) + rho * eps^2 + rho_1 * eps
    s.t. x_{k+1} = A x_k + B u_k + B_d d,   y_k = C_y x_k
         u_min <= u_k <= u_max,  |du_k| <= du_max                    (hard: fin limits, fin rate)
         |y_soft,k| <= y_max + eps,  eps >= 0                         (soft: pitch, pitch rate)
         du_k = 0 for k >= Hu                                         (moves blocked after Hu)

The QP is built in the sparse form (variables: the predicted states, the Hu inputs and one
slack; the dynamics are equality rows). ``qp_form = "condensed"`` (the default) then
eliminates the states with the dynamics rows, leaving Hu m + 1 variables (7 for the depth
loop instead of 87): each ADMM iteration costs about a quarter, and the iteration counts are
similar once the QP is well scaled (measured on the pulse case: p99 25 against 20). Well
scaled means two things done here:

* the slack's variable is eps / slack_scale with slack_scale = 1 / rho_1 by default, so the
  multiplier of ``eps >= 0`` is O(1) instead of rho_1 (1e3). Unscaled, ADMM's dual steps needed
  about 2 500 iterations to build that multiplier up on a cold start, and 400 (the limit) at
  every step for 6 s after a model update in the pulse case. (A QP that rides its soft bound
  for long, like the ``seed`` preset's, converges better unscaled: it sets ``slack_scale: 1``);
* the integrator states (depth, heading) are re-originated at their current estimate in each
  QP, so its data are the size of the tracking error rather than of the operating point, and
  OSQP's relative tolerances mean the same at 10 m as at 400 m deep.

The QP is always feasible (holding the input and a large eps satisfy it). It is set up in the
solver once per model: DAQP (the default for the condensed form: a dual active-set method, exact,
warm-started from the last working set) or OSQP (ADMM to ``solver_eps_*``; the sparse form). Each
step is one matrix-vector product for all its vectors (gradient, bounds and the estimator), a
warm-started solve, and a check of the status; the arithmetic around the solve runs in
:mod:`infante_control.mpc.step_kernels` (numba), the numpy code kept as its reference. When the
speed changes, ``set_model`` writes the new matrix values in place (same pattern).

Offset-free tracking follows MATLAB MPC Toolbox's idea of an unmeasured disturbance model with
an observer: a constant *input* disturbance d (generalized acceleration on chosen states)
is estimated with a steady-state Kalman filter on the augmented model [x; d] from the
measured outputs, and enters the predictions. (An output disturbance on depth, MATLAB's
default, is not observable here: depth is a pure integrator.) The steady-state target
(x_s, u_s) solves ``x_s = A x_s + B u_s + B_d d, C_r x_s = r`` for the terminal cost and the
input target.

References: Maciejowski, *Predictive Control with Constraints* (2002), ch. 2-3 (condensed form,
move blocking, soft constraints); Pannocchia & Rawlings, AIChE J. 49(2), 2003 (offset-free).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import NamedTuple

import daqp
import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp
from infante_core.errors import InputError

from infante_control.common.lti import zoh_discretize
from infante_control.mpc import step_kernels

QP_FORMS = ("condensed", "sparse")
#: "daqp": a dual active-set solver on the dense condensed QP (exact, warm-started from the last
#: working set); "osqp": ADMM to the tolerances below (either QP form).
QP_SOLVERS = ("daqp", "osqp")

#: What ``set_model`` derives from a (model, settings) pair, shared by every LinearMpc of the
#: process: a scheduled MPC rebuilds on a speed grid, and the runs of a campaign pass through
#: the same few grid speeds (a rebuild costs ~20 ms: a Riccati equation, a condensation).
#: The arrays are shared by the instances, read-only (a write to one raises); the solver, the
#: per-step buffers and the run state (estimate, plan) are never shared.
_MODEL_CACHE: dict[bytes, tuple[dict, tuple]] = {}
_MODEL_CACHE_SIZE = 64
_SOLVER_ATTRIBUTES = frozenset(("_solver", "_ext", "_solved_value", "_P_csc", "_P_perm", "_A_csc", "_A_perm",
                                "_qp_patterns", "_w", "_data", "_data_q", "_data_l", "_data_u", "_data_next",
                                "_cold_sense", "_qp_dense"))
#: DAQP's exit flags (its documentation's names) as the status a step reports.
_DAQP_STATUS = {1: "solved", 2: "solved (soft constraints violated)", -1: "primal infeasible",
                -2: "cycling detected", -3: "unbounded", -4: "iteration limit reached", -5: "nonconvex",
                -6: "initial working set overdetermined"}
#: The attributes set_model sets (learnt from the first instance built; see set_model).
_MODEL_NAMES: set[str] = set()
#: What a LinearMpc carries from step to step (set by __init__ and reset, not by set_model).
_RUN_STATE = frozenset(("settings", "x_hat", "_plan_start", "initialized", "u_prev", "plan", "plan_index",
                        "cold_starts_failed"))


def _model_key(model, settings) -> bytes:
    """A key that changes with any number of the model or any setting."""
    parts = [repr(settings).encode()]
    for field in dataclasses.fields(model):
        value = np.ascontiguousarray(getattr(model, field.name), dtype=float)
        parts += [field.name.encode(), repr(value.shape).encode(), value.tobytes()]
    return b"\0".join(parts)


@dataclasses.dataclass(frozen=True)
class MpcSettings:
    """Tuning of one MPC loop. Weights are the seed's w (squared in the cost).

    Attributes
    ----------
    sample_time_s : float
        Control period Ts [s].
    prediction_horizon, control_horizon : int
        Hp and Hu (1 <= Hu <= Hp).
    output_weights : tuple of float, shape (ny,)
        W_y on the controlled outputs (in the order of ``C_y``'s rows).
    input_weights, input_rate_weights : tuple of float, shape (m,)
        W_u and W_du.
    soft_limits : tuple of float, shape (n_soft,)
        |y_soft| <= limit, one per row of ``C_soft`` [output units].
    terminal_cost : bool
        Add the LQR cost-to-go of (W_y, W_u) at the end of the horizon.
    ramp_target : bool
        Centre the terminal cost and the input target on the steady motion along a ramp
        reference (``reference_rate``; a turn's heading) instead of a steady state (which a ramp
        does not have, so the loop lags it). For references that do ramp persistently; a depth
        profile that levels off is better served by the steady target (its overshoot grows).
    slack_weight, slack_linear_weight : float
        rho (quadratic) and rho_1 (linear, makes the penalty exact) on the slack.
    solver_eps_abs, solver_eps_rel : float
        OSQP's termination tolerances (on the QP as posed: inputs in rad, states in their units).
    qp_form : str
        "condensed" (the states eliminated; default) or "sparse" (states kept, dynamics as rows).
    qp_solver : str or None
        "daqp" (condensed form only) or "osqp"; see :data:`QP_SOLVERS`. None (the default):
        DAQP for the condensed form, OSQP for the sparse one.
    slack_scale : float or None
        The slack's variable is eps / slack_scale; None: 1 / slack_linear_weight (see set_model).
    max_iterations : int
        OSQP's iteration limit per step (ten times that for the first, cold, solve).
    process_noise, measurement_noise : tuple of float
        Diagonal covariances for the Kalman filter: first the n states, then the n_d
        disturbances; one per measured output.
    """

    sample_time_s: float
    prediction_horizon: int
    control_horizon: int
    output_weights: tuple[float, ...]
    input_weights: tuple[float, ...]
    input_rate_weights: tuple[float, ...]
    soft_limits: tuple[float, ...]
    terminal_cost: bool = True
    ramp_target: bool = False
    slack_weight: float = 10.0
    slack_linear_weight: float = 1e3
    process_noise: tuple[float, ...] = ()
    measurement_noise: tuple[float, ...] = ()
    max_iterations: int = 400
    solver_eps_abs: float = 1e-4
    solver_eps_rel: float = 1e-4
    qp_form: str = "condensed"
    slack_scale: float | None = None
    qp_solver: str | None = None

    @property
    def solver(self) -> str:
        """The QP solver flown: ``qp_solver``, or by default DAQP for the condensed form and OSQP for the sparse."""
        if self.qp_solver is not None:
            return self.qp_solver
        return "daqp" if self.qp_form == "condensed" else "osqp"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sample_time_s) and self.sample_time_s > 0):
            raise InputError(f"sample_time_s must be > 0 s, got {self.sample_time_s!r}")
        if not 1 <= self.control_horizon <= self.prediction_horizon:
            raise InputError(f"need 1 <= control_horizon ({self.control_horizon}) <= prediction_horizon "
                             f"({self.prediction_horizon})")
        for name in ("output_weights", "input_weights", "input_rate_weights", "soft_limits", "process_noise",
                     "measurement_noise"):
            for i, v in enumerate(getattr(self, name)):
                if not (math.isfinite(v) and v >= 0):
                    raise InputError(f"{name}[{i}] must be a finite number >= 0, got {v!r}")
        if self.qp_form not in QP_FORMS:
            raise InputError(f"qp_form must be one of {QP_FORMS}, got {self.qp_form!r}")
        if self.qp_solver is not None and self.qp_solver not in QP_SOLVERS:
            raise InputError(f"qp_solver must be one of {QP_SOLVERS}, got {self.qp_solver!r}")
        if self.qp_solver == "daqp" and self.qp_form != "condensed":
            raise InputError(f"qp_solver 'daqp' solves the condensed QP only, got qp_form {self.qp_form!r}")
        if self.slack_scale is not None and not (math.isfinite(self.slack_scale) and self.slack_scale > 0):
            raise InputError(f"slack_scale must be a finite number > 0, got {self.slack_scale!r}")
        for name in ("solver_eps_abs", "solver_eps_rel"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0 < v < 1):
                raise InputError(f"{name} must be in (0, 1), got {v!r}")


@dataclasses.dataclass(frozen=True)
class PlantModel:
    """A continuous-time linear model in deviation from trim, with its output maps.

    A (n, n), B (n, m), B_d (n, n_d): disturbance input; C_meas (p, n): measured outputs;
    C_y (ny, n): controlled outputs; C_soft (n_soft, n): softly bounded outputs;
    u_min, u_max (m,): input bounds [input units, deviation from trim];
    du_max (m,): largest move per sample.
    """

    A: np.ndarray
    B: np.ndarray
    B_d: np.ndarray
    C_meas: np.ndarray
    C_y: np.ndarray
    C_soft: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    du_max: np.ndarray

    def __post_init__(self) -> None:
        """Every matrix 2-D and finite, the shapes consistent, the bounds ordered (InputError names the field).

        Examples
        --------
        >>> PlantModel(A=np.eye(2), B=np.ones((2, 1)), B_d=np.ones((2, 1)), C_meas=np.eye(3), C_y=np.eye(2),
        ...            C_soft=np.eye(2), u_min=[-1.0], u_max=[1.0], du_max=[0.1])
        Traceback (most recent call last):
        ...
        infante_core.errors.InputError: PlantModel.C_meas has shape (3, 3); it must have 2 columns (A is 2 x 2)
        """
        for name in ("A", "B", "B_d", "C_meas", "C_y", "C_soft"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim != 2:
                raise InputError(f"PlantModel.{name} must be a matrix, got shape {value.shape}")
            if not np.all(np.isfinite(value)):
                raise InputError(f"PlantModel.{name} has non-finite entries")
            object.__setattr__(self, name, value)
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise InputError(f"PlantModel.A has shape {self.A.shape}; it must be square")
        for name in ("B", "B_d"):
            if getattr(self, name).shape[0] != n:
                raise InputError(f"PlantModel.{name} has shape {getattr(self, name).shape}; it must have {n} rows "
                                 f"(A is {n} x {n})")
        for name in ("C_meas", "C_y", "C_soft"):
            if getattr(self, name).shape[1] != n:
                raise InputError(f"PlantModel.{name} has shape {getattr(self, name).shape}; it must have {n} columns "
                                 f"(A is {n} x {n})")
        m = self.B.shape[1]
        for name in ("u_min", "u_max", "du_max"):
            value = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if value.shape != (m,):
                raise InputError(f"PlantModel.{name} has {value.size} entries; B has {m} inputs")
            if np.any(np.isnan(value)):
                raise InputError(f"PlantModel.{name} has NaN entries: {value.tolist()}")
            object.__setattr__(self, name, value)
        if np.any(self.u_min > self.u_max):
            raise InputError(f"PlantModel.u_min {self.u_min.tolist()} exceeds u_max {self.u_max.tolist()}")
        if np.any(self.du_max <= 0):
            raise InputError(f"PlantModel.du_max must be > 0 per input, got {self.du_max.tolist()}")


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
    fallback: str = ""  # "" | "shifted_plan" | "reinitialized" | "safe" (see LinearMpc.step)


#: Consecutive steps a cold start may fail, the applied input held, before the MPC gives up and asks
#: for the safe command (3 s at the tuned preset's 10 Hz).
COLD_START_STEPS = 30


class _CostWeights(NamedTuple):
    """Eq. (19)'s weight matrices (squared), the terminal cost, C_y' Qy C_y and each u_j's uses."""

    Qy: np.ndarray
    Ru: np.ndarray
    Sdu: np.ndarray
    P_term: np.ndarray
    Qstate: np.ndarray
    uses: np.ndarray


class LinearMpc:
    """Linear MPC with input-disturbance estimation (see the module docstring).

    Parameters
    ----------
    model : PlantModel
    settings : MpcSettings
    compiled : bool
        The arithmetic around the solve through :mod:`~infante_control.mpc.step_kernels`
        (default), or through numpy as first written (the kernels' reference, ``False``).
    """

    def __init__(self, model: PlantModel, settings: MpcSettings, compiled: bool = True):
        self.settings = settings
        self.compiled = bool(compiled)
        self._solver: osqp.OSQP | None = None
        self.set_model(model)
        self.reset()
        self.cold_starts_failed = 0  # consecutive steps whose cold start was not solved either

    # ------------------------------------------------------------------ model-dependent matrices
    def set_model(self, model: PlantModel) -> None:
        """(Re)build every model-dependent matrix; OSQP's matrices are updated in place.

        Sparse form: z = [x_1 .. x_Hp, u_0 .. u_{Hu-1}, e] (e = eps / slack_scale) with the
        dynamics as equality rows; the condensed form is derived from it in ``_condense``.
        The steps, in order: check and discretize the model, the cost's weights and Hessian,
        the constraint rows, their fixed bounds, the gradient map, the estimator, the per-step
        matrices folded from both, the integrator states re-originated per QP, and the solver.

        Raises
        ------
        ValueError
            When the weights or soft limits do not fit the model, the disturbance model is not
            detectable, or a model update would change the QP's sparsity pattern.
        """
        key = _model_key(model, self.settings)
        cached = _MODEL_CACHE.get(key)
        if cached is not None:
            attributes, qp = cached
            self.__dict__.update(attributes)  # shared, read-only
            self._install_qp(*qp)
            self._make_step_buffers()
            return
        fresh, before = not hasattr(self, "_nz"), set(vars(self))  # fresh: the first model of this instance
        self._discretize(model)
        weights = self._cost_weights(model)
        P_values = self._hessian(weights)
        A_pattern, A_values = self._constraint_rows(model)
        self._fixed_bounds(model)
        Mq = self._gradient_map(model, weights)
        self._estimator(model)
        self._re_originated_states(model)
        self._fold_estimate_and_target(model, Mq)
        qp = self._load_solver(P_values, A_pattern, A_values)
        self._fold_step_matrices()
        self._make_step_buffers()
        if len(_MODEL_CACHE) >= _MODEL_CACHE_SIZE:
            _MODEL_CACHE.pop(next(iter(_MODEL_CACHE)))
        if fresh and not _MODEL_NAMES:  # what set_model sets: learnt once, from an instance that had nothing yet
            _MODEL_NAMES.update(set(vars(self)) - before - _SOLVER_ATTRIBUTES - _RUN_STATE)
        # only those: an attribute someone else put on this instance (a test's wrapper) is not the model's
        made = {k: v for k, v in vars(self).items() if k in _MODEL_NAMES}
        for value in made.values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False  # shared by every instance from now on: a write would be a bug
        _MODEL_CACHE[key] = (made, qp)

    def _discretize(self, model: PlantModel) -> None:
        """Check the settings against the model, discretize it (ZOH), record the QP's dimensions."""
        s = self.settings
        n, m = model.B.shape
        nd = model.B_d.shape[1]
        ny, ns, p = model.C_y.shape[0], model.C_soft.shape[0], model.C_meas.shape[0]
        if len(s.output_weights) != ny or len(s.input_weights) != m or len(s.input_rate_weights) != m:
            raise InputError(f"weights do not fit the model: {ny} outputs, {m} inputs")
        if len(s.soft_limits) != ns:
            raise InputError(f"soft_limits has {len(s.soft_limits)} entries, the model {ns} soft outputs")
        ts, hp, hu = s.sample_time_s, s.prediction_horizon, s.control_horizon
        Ad, Bboth = zoh_discretize(model.A, np.hstack([model.B, model.B_d]), ts)
        Bd, Bdd = Bboth[:, :m], Bboth[:, m:]
        self.model, self.Ad, self.Bd, self.Bdd = model, Ad, Bd, Bdd
        self.n, self.m, self.nd, self.ny, self.ns, self.p = n, m, nd, ny, ns, p
        self._hp, self._hu = hp, hu
        nx, nu = n * hp, m * hu
        nz = nx + nu + 1
        self._nz, self._nx, self._nu = nz, nx, nu
        # The slack's decision variable is e = eps / slack_scale. With the default 1 / rho_1 the
        # multiplier of e >= 0 is O(1) instead of rho_1, which ADMM's dual steps would take
        # hundreds of iterations to build up from zero (a cold start, a model update).
        if s.slack_scale is not None:
            sc = s.slack_scale
        else:
            sc = 1.0 / s.slack_linear_weight if s.slack_linear_weight > 0 else 1.0
        self._slack_scale = sc

    def _ix(self, k: int) -> int:
        """Column of x_{k+1} in z."""
        return k * self.n

    def _iu(self, j: int) -> int:
        """Column of u_j in z."""
        return self._nx + j * self.m

    def _cost_weights(self, model: PlantModel) -> _CostWeights:
        """Eq. (19)'s weights squared, the terminal cost (LQR cost-to-go or none) and input uses."""
        s, n, m, hp, hu = self.settings, self.n, self.m, self._hp, self._hu
        Qy = np.diag(np.square(s.output_weights))
        Ru = np.diag(np.square(s.input_weights))
        Sdu = np.diag(np.square(s.input_rate_weights))
        if s.terminal_cost:
            Qx = model.C_y.T @ Qy @ model.C_y + 1e-6 * np.eye(n)
            P_term = scipy.linalg.solve_discrete_are(self.Ad, self.Bd, Qx, Ru + Sdu + 1e-6 * np.eye(m))
        else:
            P_term = np.zeros((n, n))
        self.P_terminal = P_term
        # how many prediction steps use each u_j (the last one is held to the end)
        uses = np.array([1] * (hu - 1) + [hp - hu + 1], dtype=float)
        return _CostWeights(Qy, Ru, Sdu, P_term, model.C_y.T @ Qy @ model.C_y, uses)

    def _hessian(self, w: _CostWeights) -> np.ndarray:
        """Cost 0.5 z' P z + q' z with P = 2 W: its upper triangle on a fixed pattern (values returned)."""
        s, n, m, hp, hu = self.settings, self.n, self.m, self._hp, self._hu
        ix, iu, ieps, sc = self._ix, self._iu, self._nz - 1, self._slack_scale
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
        add_p(ieps, ieps, np.array([[s.slack_weight * sc * sc]]))
        self._P_pattern = sorted(P_entries)
        return np.array([P_entries[k] for k in self._P_pattern])

    def _constraint_rows(self, model: PlantModel) -> tuple[list[tuple[int, int]], np.ndarray]:
        """Rows on a fixed pattern: dynamics, input box, rate, soft upper, soft lower, eps >= 0."""
        n, m, ns, hp, hu, nx, nu = self.n, self.m, self.ns, self._hp, self._hu, self._nx, self._nu
        ix, iu, ieps, sc, Ad, Bd = self._ix, self._iu, self._nz - 1, self._slack_scale, self.Ad, self.Bd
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
        self._rows_box = row
        for j in range(nu):
            A_entries.append((row + j, nx + j, 1.0))
        row += nu
        self._rows_rate = row
        for j in range(hu):
            for i in range(m):
                A_entries.append((row + j * m + i, iu(j) + i, 1.0))
                if j > 0:
                    A_entries.append((row + j * m + i, iu(j - 1) + i, -1.0))
        row += nu
        self._rows_soft = row
        for sign in (-1.0, 1.0):  # C_soft x_k - eps <= lim ; C_soft x_k + eps >= -lim
            for k in range(hp):
                for i in range(ns):
                    for j in range(n):
                        A_entries.append((row + i, ix(k) + j, model.C_soft[i, j]))
                    A_entries.append((row + i, ieps, sign * sc))
                row += ns
        A_entries.append((row, ieps, 1.0))
        row += 1
        self._n_rows = row
        return [(r, c) for r, c, _ in A_entries], np.array([v for _, _, v in A_entries])

    def _fixed_bounds(self, model: PlantModel) -> None:
        """The parts of the rows' bounds that do not change from step to step."""
        s, ns, hp, hu, nu, n_rows = self.settings, self.ns, self._hp, self._hu, self._nu, self._n_rows
        soft_lim = np.tile(np.asarray(s.soft_limits, dtype=float), hp)
        self._l0 = np.zeros(n_rows)
        self._u0 = np.zeros(n_rows)
        nsoft = ns * hp
        self._l0[self._rows_box:self._rows_box + nu] = np.tile(model.u_min, hu)
        self._u0[self._rows_box:self._rows_box + nu] = np.tile(model.u_max, hu)
        self._l0[self._rows_rate:self._rows_rate + nu] = -np.tile(model.du_max, hu)
        self._u0[self._rows_rate:self._rows_rate + nu] = np.tile(model.du_max, hu)
        self._l0[self._rows_soft:self._rows_soft + nsoft] = -np.inf
        self._u0[self._rows_soft:self._rows_soft + nsoft] = soft_lim
        self._l0[self._rows_soft + nsoft:self._rows_soft + 2 * nsoft] = -soft_lim
        self._u0[self._rows_soft + nsoft:self._rows_soft + 2 * nsoft] = np.inf
        self._l0[-1], self._u0[-1] = 0.0, np.inf

    def _gradient_map(self, model: PlantModel, w: _CostWeights) -> np.ndarray:
        """Mq with q = Mq @ [r; r_rate; x_s; u_t; u_prev] + q_eps (the gradient is linear in those)."""
        s, n, m, ny, hp, hu, nz = self.settings, self.n, self.m, self.ny, self._hp, self._hu, self._nz
        ix, iu, ts = self._ix, self._iu, s.sample_time_s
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
        self._q_eps = s.slack_linear_weight * self._slack_scale
        return Mq

    def _estimator(self, model: PlantModel) -> None:
        """Steady-state Kalman filter on [x; d] (input disturbance, offset-free tracking)."""
        s, n, m, nd, p, Ad, Bd, Bdd = self.settings, self.n, self.m, self.nd, self.p, self.Ad, self.Bd, self.Bdd
        Aa = np.block([[Ad, Bdd], [np.zeros((nd, n)), np.eye(nd)]])
        Ca = np.hstack([model.C_meas, np.zeros((p, nd))])
        Qn = np.diag(s.process_noise) if s.process_noise else np.diag([1e-4] * n + [1e-3] * nd)
        Rn = np.diag(s.measurement_noise) if s.measurement_noise else np.diag([1e-4] * p)
        obs = np.vstack([np.hstack([np.eye(n) - Ad, -Bdd]), np.hstack([model.C_meas, np.zeros((p, nd))])])
        if np.linalg.matrix_rank(obs) < n + nd:
            raise InputError("the disturbance model is not detectable from the measured outputs")
        Pk = scipy.linalg.solve_discrete_are(Aa.T, Ca.T, Qn, Rn)
        self.L = Pk @ Ca.T @ np.linalg.inv(Ca @ Pk @ Ca.T + Rn)
        self.Aa, self.Ba, self.Ca = Aa, np.vstack([Bd, np.zeros((nd, m))]), Ca

    def _fold_estimate_and_target(self, model: PlantModel, Mq: np.ndarray) -> None:
        """Fold the per-step work into constant matrices.

        All of it is linear in the estimate, the reference and u_prev: the measurement update,
        the steady-state target, the gradient and the dynamics rows' bounds.
        """
        n, m, nd, ny, hp, nz = self.n, self.m, self.nd, self.ny, self._hp, self._nz
        Ad, Bd, Bdd = self.Ad, self.Bd, self.Bdd
        self._target_pinv = np.linalg.pinv(np.block([[np.eye(n) - Ad, -Bd], [model.C_y, np.zeros((ny, m))]]))
        self._E_prior = np.eye(n + nd) - self.L @ self.Ca  # est = E_prior x_hat + L y
        T_d = self._target_pinv @ np.vstack([Bdd, np.zeros((ny, nd))])  # [x_s; u_t] = T_d d + T_r r
        T_r = self._target_pinv @ np.vstack([np.zeros((n, ny)), np.eye(ny)])
        # A ramp reference r + rate t (a turn's heading) has no steady state: with ramp_target the
        # terminal target is the steady *motion* along it at the horizon's end, the integrator
        # states growing by ts rate per step, the others constant, so that
        # (I - A) x_s - B u_s = B_d d - ts S rate and C_y x_s = r + Hp ts rate (S: the output
        # rates on the integrator states). Without it the terminal cost pulls towards a steady
        # state that lags the ramp (0.37 m of cross-track on the 100 m circle, plain LOS).
        ts = self.settings.sample_time_s
        S = np.zeros((n, ny))
        S[self._origin_states] = np.linalg.pinv(model.C_y[:, self._origin_states])
        T_rate = self._target_pinv @ np.vstack([-ts * S, hp * ts * np.eye(ny)]) * float(self.settings.ramp_target)
        Mq_r, Mq_rate = Mq[:, :ny], Mq[:, ny:2 * ny]
        Mq_target, Mq_u = Mq[:, 2 * ny:2 * ny + n + m], Mq[:, 2 * ny + n + m:]
        self._Q_r = Mq_r + Mq_target @ T_r
        self._Q_rate = Mq_rate + Mq_target @ T_rate
        self._Q_est = np.hstack([np.zeros((nz, n)), Mq_target @ T_d])
        self._Q_u = Mq_u
        dyn = np.zeros((n * hp, n + nd))  # dynamics rows' bound: A x0 on the first block, Bd d on all
        dyn[:n, :n] = Ad
        dyn[:, n:] = np.tile(Bdd, (hp, 1))
        self._dyn_bounds = dyn

    def _re_originated_states(self, model: PlantModel) -> None:
        """Integrator states (depth, heading): their origin is moved to the estimate in each QP.

        A_d e_i = e_i and no soft bound on them, so their origin is
        arbitrary, so each QP is posed with it at the current estimate. Exact (the plan is
        unchanged), and it keeps the QP's data the size of the tracking error, not of the
        operating point (10 m or 400 m deep, the tenth lap of a circle): OSQP's relative
        tolerances then mean the same thing everywhere.
        """
        n, Ad = self.n, self.Ad
        self._origin_states = np.array([i for i in range(n) if np.allclose(Ad[:, i], np.eye(n)[:, i], atol=1e-12)
                                        and not np.any(model.C_soft[:, i])], dtype=int)
        self._C_y_origin = model.C_y[:, self._origin_states]

    def _load_solver(self, P_values: np.ndarray, A_pattern: list[tuple[int, int]], A_values: np.ndarray) -> tuple:
        """The QP's matrices (condensed or sparse) handed to OSQP; returns them (patterns and values)."""
        s, nx = self.settings, self._nx
        if s.qp_form == "condensed":
            qp = self._condense(P_values, A_pattern, A_values)
            self._qp_offset, self._qp_rows_from = 0, 0  # where the inputs start; the first inequality row
        else:
            self._qp_offset, self._qp_rows_from = nx, self._rows_box
            qp = (self._P_pattern, P_values, A_pattern, A_values)
        self._install_qp(*qp)
        return qp

    def _install_qp(self, qp_P_pattern, qp_P_values, qp_A_pattern, qp_A_values) -> None:
        """Set the solver up on the first model; write the new values in place on a model update."""
        s, nz, nx, n_rows = self.settings, self._nz, self._nx, self._n_rows
        nv = nz - nx if s.qp_form == "condensed" else nz  # the QP's variables: [u; eps] or [x; u; eps]
        n_qp_rows = n_rows - (self._rows_box if s.qp_form == "condensed" else 0)
        if s.solver == "daqp":
            self._install_daqp(qp_P_pattern, qp_P_values, qp_A_pattern, qp_A_values, nv, n_qp_rows)
            return
        if self._solver is None:
            self._P_csc, self._P_perm = _pattern_csc(qp_P_pattern, qp_P_values, (nv, nv))
            self._A_csc, self._A_perm = _pattern_csc(qp_A_pattern, qp_A_values, (n_qp_rows, nv))
            self._qp_patterns = (qp_P_pattern, qp_A_pattern)
            self._solver = osqp.OSQP()
            infinity = self._solver.constant("OSQP_INFTY")
            self._l0 = np.clip(self._l0, -infinity, infinity)
            self._u0 = np.clip(self._u0, -infinity, infinity)
            rows_qp = slice(n_rows - n_qp_rows, n_rows)
            self._solver.setup(P=self._P_csc, q=np.zeros(nv), A=self._A_csc, l=self._l0[rows_qp].copy(),
                               u=self._u0[rows_qp].copy(), verbose=False, warm_starting=True, polishing=False,
                               eps_abs=s.solver_eps_abs, eps_rel=s.solver_eps_rel, max_iter=s.max_iterations,
                               check_termination=5, adaptive_rho=True)
            # The extension object behind osqp.OSQP: the same solver and data, without the
            # wrapper's per-call bookkeeping (a result namespace, a deprecation warning, bound
            # clipping), which cost about twice the solve itself on this problem size.
            self._ext = self._solver._solver
            self._solved_value = osqp.SolverStatus.OSQP_SOLVED
        else:
            if (qp_P_pattern, qp_A_pattern) != self._qp_patterns:
                raise InputError("model update changed the QP's sparsity pattern (dimensions differ)")
            self._A_csc.data[:] = qp_A_values[self._A_perm]
            self._P_csc.data[:] = qp_P_values[self._P_perm]
            self._solver.update(Px=self._P_csc.data, Ax=self._A_csc.data)
            infinity = self._solver.constant("OSQP_INFTY")
            self._l0 = np.clip(self._l0, -infinity, infinity)
            self._u0 = np.clip(self._u0, -infinity, infinity)

    def _install_daqp(self, qp_P_pattern, qp_P_values, qp_A_pattern, qp_A_values, nv: int, n_qp_rows: int) -> None:
        """DAQP on the dense condensed QP: set up on the first model, its H and A replaced on a model update.

        DAQP (Arnstrom, Bemporad & Axehill, IEEE TAC 67(8), 2022) is a dual active-set method
        for small dense QPs, the MPC's case (7 variables, 92 rows for the depth loop). It solves
        each QP exactly (to its 1e-6 primal tolerance, instead of ADMM's 1e-3 here), and its
        model keeps the last working set, so a warm-started step takes 1-2 iterations. A step
        whose plan was dropped (``reset``) starts from an empty working set.
        """
        H_upper = np.zeros((nv, nv))
        for (r, c), v in zip(qp_P_pattern, qp_P_values):
            H_upper[r, c] = v
        H = H_upper + np.triu(H_upper, 1).T
        A = np.zeros((n_qp_rows, nv))
        for (r, c), v in zip(qp_A_pattern, qp_A_values):
            A[r, c] = v
        self._qp_dense = (H, A)  # what DAQP is given (for inspection and the benchmarks' exact reference)
        infinity = 1e30  # DAQP_INF: a bound at or beyond it is no bound
        self._l0 = np.clip(self._l0, -infinity, infinity)
        self._u0 = np.clip(self._u0, -infinity, infinity)
        rows_qp = slice(self._n_rows - n_qp_rows, self._n_rows)
        if self._solver is None:
            self._qp_patterns = (qp_P_pattern, qp_A_pattern)
            self._solver = daqp.Model()
            flag, _ = self._solver.setup(H, np.zeros(nv), A, self._u0[rows_qp].copy(), self._l0[rows_qp].copy())
            if flag < 0:
                raise InputError(f"DAQP could not set the QP up: {_DAQP_STATUS.get(flag, flag)} (exit flag {flag})")
            self._solver.settings = {"iter_limit": self.settings.max_iterations}
            self._ext = None  # no OSQP extension: _solve_step takes DAQP's path
            self._solved_value = 1
            self._cold_sense = np.zeros(n_qp_rows, dtype=np.int32)  # no constraint in the working set
        else:
            if (qp_P_pattern, qp_A_pattern) != self._qp_patterns:
                raise InputError("model update changed the QP's sparsity pattern (dimensions differ)")
            flag = self._solver.update(H=H, A=A)
            if flag < 0:
                raise InputError(f"DAQP could not take the new model: exit flag {flag}")

    def _condense(self, P_values, A_pattern, A_values):
        """Eliminate the predicted states with the dynamics rows: z = T v + G b, v = [u; eps].

        b is the dynamics rows' right-hand side (A x0 + Bd d, Bd d, ...). Returns the condensed
        Hessian (upper triangle, dense) and the remaining rows' matrix on its *structural*
        pattern (causality: x_{k+1} depends on u_j for j <= k only), so that any model of the
        same dimensions has the same pattern and ``set_model`` can write values in place.
        """
        nz, nx, rb, n_rows = self._nz, self._nx, self._rows_box, self._n_rows
        P_upper = np.zeros((nz, nz))
        for (r, c), v in zip(self._P_pattern, P_values):
            P_upper[r, c] = v
        P_full = P_upper + np.triu(P_upper, 1).T
        A_full = np.zeros((n_rows, nz))
        A_struct = np.zeros((n_rows, nz), dtype=bool)
        for (r, c), v in zip(A_pattern, A_values):
            A_full[r, c] = v
            A_struct[r, c] = True
        E_x, E_v = A_full[:rb, :nx], A_full[:rb, nx:]
        E_x_inv = np.linalg.inv(E_x)
        T = np.vstack([-E_x_inv @ E_v, np.eye(nz - nx)])
        G = np.vstack([E_x_inv, np.zeros((nz - nx, rb))])
        # structural pattern of E_x^{-1} (reachability through the dynamics rows), then of T
        reach = np.eye(nx, dtype=bool)
        step = A_struct[:rb, :nx].copy()
        np.fill_diagonal(step, False)
        for _ in range(nx):
            grown = reach | ((reach.astype(int) @ step.astype(int)) > 0)
            if np.array_equal(grown, reach):
                break
            reach = grown
        T_struct = np.vstack([(reach.astype(int) @ A_struct[:rb, nx:].astype(int)) > 0, np.eye(nz - nx, dtype=bool)])
        A_rest = A_full[rb:]
        A_qp = A_rest @ T
        A_qp_struct = (A_struct[rb:].astype(int) @ T_struct.astype(int)) > 0
        H = T.T @ P_full @ T
        nv = nz - nx
        P_pattern = [(i, j) for j in range(nv) for i in range(j + 1)]
        A_qp_pattern = [(int(i), int(j)) for i, j in zip(*np.nonzero(A_qp_struct))]
        self._T, self._G, self._P_full, self._A_rest = T, G, P_full, A_rest
        return (P_pattern, np.array([H[i, j] for i, j in P_pattern]), A_qp_pattern,
                np.array([A_qp[i, j] for i, j in A_qp_pattern]))

    def _fold_step_matrices(self) -> None:
        """One matrix for all per-step linear algebra.

        Everything a step needs before the solve is linear in w = [x_hat; y_meas; reference;
        reference_rate; u_prev]: the measurement update, the origin shift of the integrator
        states, the steady-state target, the gradient, the dynamics and rate bounds, and the
        part of the next prior estimate that does not depend on the new input. So
        ``[q; l; u; A_a est] = M w + c`` is one matrix-vector product per step.
        """
        n, nd, p, ny, m, nz, rows = self.n, self.nd, self.p, self.ny, self.m, self._nz, self._n_rows
        na = n + nd
        widths = (na, p, ny, ny, m)
        offsets = np.cumsum((0,) + widths)
        self._w_slices = tuple(slice(int(a), int(b)) for a, b in zip(offsets[:-1], offsets[1:]))
        nw = int(offsets[-1])
        sx, sy, sr, srr, su = self._w_slices

        def pick(sl: slice, size: int) -> np.ndarray:
            block = np.zeros((size, nw))
            block[:, sl] = np.eye(size)
            return block

        K_est = np.zeros((na, nw))
        K_est[:, sx] = self._E_prior
        K_est[:, sy] = self.L
        self._K_est = K_est  # the corrected estimate of a step: K_est w (for predicted_outputs)
        origin = np.zeros((na, na))
        origin[self._origin_states, self._origin_states] = 1.0
        K_qp = (np.eye(na) - origin) @ K_est  # the estimate with the integrator states at 0
        K_ref = pick(sr, ny) - self._C_y_origin @ K_est[self._origin_states]
        Mq = self._Q_r @ K_ref + self._Q_est @ K_qp + self._Q_u @ pick(su, m) + self._Q_rate @ pick(srr, ny)
        q0 = np.zeros(nz)
        q0[-1] = self._q_eps
        M_bounds = np.zeros((rows, nw))
        M_bounds[:self._rows_box] = self._dyn_bounds @ K_qp
        M_bounds[self._rows_rate:self._rows_rate + m] = pick(su, m)
        M_next = self.Aa @ K_est
        l0, u0 = self._l0, self._u0
        if self.settings.qp_form == "condensed":  # q_v = T'(q + P G b), rows: l - A_rest G b (b: dynamics rows)
            rb = self._rows_box
            M_dyn = M_bounds[:rb]
            Mq = self._T.T @ (Mq + self._P_full @ self._G @ M_dyn)
            q0 = self._T.T @ q0
            M_bounds = M_bounds[rb:] - self._A_rest @ self._G @ M_dyn
            l0, u0 = l0[rb:], u0[rb:]
        nv, nr = Mq.shape[0], M_bounds.shape[0]
        # the constant part is the last column, against a 1 at the end of w
        constant = np.concatenate([q0, l0, u0, np.zeros(na)])
        self._M_step = np.ascontiguousarray(np.column_stack([np.vstack([Mq, M_bounds, M_bounds, M_next]), constant]))
        self._step_sizes = (nw, nv, nr)
        model = self.model
        self._limits = list(zip(model.u_min.tolist(), model.u_max.tolist(), model.du_max.tolist()))
        self._u_lo, self._u_hi, self._du_max = model.u_min.copy(), model.u_max.copy(), model.du_max.copy()

    def _make_step_buffers(self) -> None:
        """The per-step work vectors: w, and [q; l; u; next] with its four parts as views of one array.

        Made per instance, never cached (a deep copy would cut the views from their array).
        """
        nw, nv, nr = self._step_sizes
        self._w = np.zeros(nw + 1)
        self._w[-1] = 1.0
        self._data = np.zeros(self._M_step.shape[0])
        d = self._data
        self._data_q, self._data_l = d[:nv], d[nv:nv + nr]
        self._data_u, self._data_next = d[nv + nr:nv + 2 * nr], d[nv + 2 * nr:]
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
            so that an override or a stuck actuator is seen instead of assumed away.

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
            self.x_hat = np.concatenate([np.linalg.pinv(self.model.C_meas) @ y_meas, np.zeros(self.nd)])
            self.initialized = True
        if u_applied is not None and self.plan is not None and self.compiled:
            u_applied = np.asarray(u_applied, dtype=float)
            if u_applied.shape == self.u_prev.shape:  # not finite: ignored (the kernel's third value)
                self.x_hat, self.u_prev, _ = step_kernels.measured_input(u_applied, self.u_prev, self.x_hat, self.Ba,
                                                                         self._u_lo, self._u_hi)
        elif u_applied is not None and self.plan is not None:
            u_applied = np.asarray(u_applied, dtype=float)
            if u_applied.shape == self.u_prev.shape and np.all(np.isfinite(u_applied)):
                # the prediction assumed u_prev; the plant got u_applied, which no actuator puts
                # beyond its limits: a measurement outside them is clamped, never planned from
                u_applied = np.clip(u_applied, self.model.u_min, self.model.u_max)
                self.x_hat = self.x_hat + self.Ba @ (u_applied - self.u_prev)
                self.u_prev = u_applied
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
        self.x_hat = np.concatenate([np.linalg.pinv(self.model.C_meas) @ y_meas, np.zeros(self.nd)])
        self.initialized = True
        retry = self._solve_step(y_meas, reference, reference_rate, start)
        if retry.solved:
            self.cold_starts_failed = 0
            return dataclasses.replace(retry, fallback="reinitialized", status=f"{result.status}; cold start solved")
        self.cold_starts_failed += 1
        self.u_prev = u_prev
        if self.cold_starts_failed <= COLD_START_STEPS:
            held = np.clip(u_prev, self.model.u_min, self.model.u_max)
            return dataclasses.replace(retry, u=held, fallback="reinitialized",
                                       status=f"{result.status}; cold start {self.cold_starts_failed} of "
                                              f"{COLD_START_STEPS} not solved ({retry.status}), input held")
        return dataclasses.replace(retry, fallback="safe",
                                   status=f"{result.status}; {COLD_START_STEPS} cold starts in a row not solved")

    def _solve_step(self, y_meas: np.ndarray, reference: np.ndarray, reference_rate: np.ndarray | None,
                    start: float) -> MpcResult:
        """Pose and solve this step's QP; apply the plan, or the shifted plan, or hold."""
        w = self._w
        if self.compiled:
            rate = self._zero_rate if reference_rate is None else reference_rate
            step_kernels.pose(self._M_step, w, self.x_hat, y_meas, reference, rate, self.u_prev, self._data)
        else:
            sx, sy, sr, srr, su = self._w_slices
            w[sx] = self.x_hat
            w[sy] = y_meas
            w[sr] = reference
            w[srr] = 0.0 if reference_rate is None else reference_rate
            w[su] = self.u_prev
            np.dot(self._M_step, w, out=self._data)  # q, l, u and the estimator's A_a est (see above)
        ext = self._ext
        if ext is None:  # DAQP
            x, _, flag, info = self._solve_daqp()
            status = _DAQP_STATUS.get(flag, f"DAQP exit flag {flag}")
            solved = flag == self._solved_value
            iterations = info["iterations"]
        else:
            ext.update_data_vec(q=self._data_q, l=self._data_l, u=self._data_u)
            if self.plan is None:  # a cold start (no warm start yet) may take longer; it happens once
                self._solver.update_settings(max_iter=10 * self.settings.max_iterations)
                ext.solve()
                self._solver.update_settings(max_iter=self.settings.max_iterations)
            else:
                ext.solve()
            info = ext.info
            status = info.status
            solved = info.status_val == self._solved_value
            iterations = info.iter
        fallback = ""
        if solved and self.compiled:
            if ext is not None:
                x, duals = ext.solution.x, ext.solution.y[self._qp_rows_from:]
            else:
                duals = info["lam"]
            code, plan, u, slack, act, x_next = step_kernels.finish(
                x, duals, self._qp_offset, self._hu, self.m, self._slack_scale, self.u_prev, self._u_lo, self._u_hi,
                self._du_max, self._data_next, self.Ba)
            if code == 0:  # the common case; otherwise the reference's handling below (not finite: fall back)
                self.plan, self.plan_index = plan, 0
                self._plan_start = w[:-1].copy()
                self.x_hat, self.u_prev = x_next, u
                return MpcResult(u=u, status=status, solved=True, iterations=iterations,
                                 solve_time_us=(time.perf_counter() - start) * 1e6, max_slack=slack,
                                 active_constraints=act, fallback="")
        if solved:
            if ext is not None:
                x = ext.solution.x
            plan = x[self._qp_offset:self._qp_offset + self._nu]
            solved = math.isfinite(float(plan.sum()))
            if not solved:
                status = "solved, but not finite"
        if solved:
            self.plan, self.plan_index = plan.reshape(self._hu, self.m).copy(), 0
            self._plan_start = w[:-1].copy()  # what the plan was made from (its estimate: K_est w)
            u = self.plan[0]
            slack = max(0.0, float(x[-1]) * self._slack_scale)
            duals = info["lam"] if ext is None else ext.solution.y[self._qp_rows_from:]
            act = int(np.count_nonzero(np.abs(duals) > 1e-7))
        else:
            slack, act = math.nan, 0
            if self.plan is not None and self.plan_index + 1 < self._hu:
                self.plan_index += 1
                u = self.plan[self.plan_index]
                fallback = "shifted_plan"
            else:
                u = self.u_prev
                fallback = "hold"
        u = np.array(clamp_input(u.tolist(), self.u_prev.tolist(), self._limits))
        if not math.isfinite(float(u.sum())):
            u, fallback = np.array(clamp_input(self.u_prev.tolist(), self.u_prev.tolist(), self._limits)), "hold"
        self.x_hat = self._data_next + self.Ba @ u
        self.u_prev = u
        elapsed = (time.perf_counter() - start) * 1e6
        return MpcResult(u=u, status=status, solved=solved, iterations=iterations, solve_time_us=elapsed,
                         max_slack=slack, active_constraints=act, fallback=fallback)

    def _solve_daqp(self):
        """DAQP on this step's QP: warm from the last working set, or cold (10x the iterations) without a plan."""
        d = self._solver
        if self.plan is None:  # no plan to warm-start from (the first step, after reset): an empty working set
            d.update(f=self._data_q, bupper=self._data_u, blower=self._data_l, sense=self._cold_sense)
            d.settings = {"iter_limit": 10 * self.settings.max_iterations}
            try:
                return d.solve()
            finally:
                d.settings = {"iter_limit": self.settings.max_iterations}
        d.update(f=self._data_q, bupper=self._data_u, blower=self._data_l)
        return d.solve()


def clamp_input(u: list[float], u_prev: list[float], limits: list[tuple[float, float, float]]) -> list[float]:
    """The input within its rate limit from ``u_prev`` and, above all, within its box [lo, hi].

    ``limits`` holds (lo, hi, du) per input. The box wins over the rate limit: an input held
    from a ``u_prev`` outside the box (which no actuator reaches) comes back inside it, never
    ``u_prev + du``. Every path of :meth:`LinearMpc.step` (plan, shifted plan, hold) ends here.

    Examples
    --------
    >>> clamp_input([0.5], [0.0], [(-0.4, 0.4, 0.1)])
    [0.1]
    >>> clamp_input([-1e6], [-1e6], [(-0.4, 0.4, 0.1)])
    [-0.4]
    """
    out = []
    for v, p, (lo, hi, d) in zip(u, u_prev, limits):
        if math.isfinite(p):
            v = min(max(v, p - d), p + d)
        out.append(min(max(v, lo), hi))
    return out


def _pattern_csc(pattern: list[tuple[int, int]], values: np.ndarray, shape: tuple[int, int]):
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
