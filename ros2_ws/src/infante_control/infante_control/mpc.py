"""Linear MPC on OSQP, sparse form, with offset-free estimation (pure numpy/scipy/osqp, no rclpy).

Problem (the seed's eq. 19 plus a terminal cost and soft output bounds), at each sample::

    min  sum_{k=1..Hp} |W_y (y_k - r_k)|^2 + sum_{k=0..Hp-1} |W_u (u_k - u_t)|^2 + |W_du du_k|^2
         + (x_Hp - x_s)' P (x_Hp - x_s) + rho * eps^2 + rho_1 * eps
    s.t. x_{k+1} = A x_k + B u_k + B_d d,   y_k = C_y x_k
         u_min <= u_k <= u_max,  |du_k| <= du_max                    (hard: fin limits, fin rate)
         |y_soft,k| <= y_max + eps,  eps >= 0                         (soft: pitch, pitch rate)
         du_k = 0 for k >= Hu                                         (moves blocked after Hu)

Decision variables are the predicted states, the Hu inputs and one slack (sparse form: the
dynamics are equality rows, so the Hessian stays block diagonal and well conditioned; the
condensed form of this integrating plant made OSQP's ADMM stall). The QP is always feasible
(holding the input and a large eps satisfy it). It is set up in OSQP once per model; each
step only updates the gradient and the bounds (a few matrix-vector products) and
warm-starts. When the speed changes, ``set_model`` writes the new matrix values in place
(same sparsity pattern, every entry stored).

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

import numpy as np
import osqp
import scipy.linalg
import scipy.sparse as sp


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
    slack_weight, slack_linear_weight : float
        rho (quadratic) and rho_1 (linear, makes the penalty exact) on the slack.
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
    slack_weight: float = 10.0
    slack_linear_weight: float = 1e3
    process_noise: tuple[float, ...] = ()
    measurement_noise: tuple[float, ...] = ()
    max_iterations: int = 400

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sample_time_s) and self.sample_time_s > 0):
            raise ValueError(f"sample_time_s must be > 0 s, got {self.sample_time_s!r}")
        if not 1 <= self.control_horizon <= self.prediction_horizon:
            raise ValueError(f"need 1 <= control_horizon ({self.control_horizon}) <= prediction_horizon "
                             f"({self.prediction_horizon})")
        for name in ("output_weights", "input_weights", "input_rate_weights", "soft_limits", "process_noise",
                     "measurement_noise"):
            for i, v in enumerate(getattr(self, name)):
                if not (math.isfinite(v) and v >= 0):
                    raise ValueError(f"{name}[{i}] must be a finite number >= 0, got {v!r}")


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
    fallback: str = ""  # "" | "shifted_plan" | "hold"


def discretize(A: np.ndarray, B: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretization (matrix exponential of the augmented matrix)."""
    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A
    big[:n, n:] = B
    e = scipy.linalg.expm(big * ts)
    return e[:n, :n], e[:n, n:]


class LinearMpc:
    """Condensed linear MPC with input-disturbance estimation.

    Parameters
    ----------
    model : PlantModel
    settings : MpcSettings
    """

    def __init__(self, model: PlantModel, settings: MpcSettings):
        self.settings = settings
        self._solver: osqp.OSQP | None = None
        self.set_model(model)
        self.reset()

    # ------------------------------------------------------------------ model-dependent matrices
    def set_model(self, model: PlantModel) -> None:
        """(Re)build every model-dependent matrix; OSQP's matrices are updated in place.

        Sparse form: z = [x_1 .. x_Hp, u_0 .. u_{Hu-1}, eps]; the dynamics are equality rows
        (OSQP's strength: P stays block diagonal and well conditioned, unlike the condensed
        Hessian of an integrating plant).
        """
        s = self.settings
        n, m = model.B.shape
        nd = model.B_d.shape[1]
        ny, ns, p = model.C_y.shape[0], model.C_soft.shape[0], model.C_meas.shape[0]
        if len(s.output_weights) != ny or len(s.input_weights) != m or len(s.input_rate_weights) != m:
            raise ValueError(f"weights do not fit the model: {ny} outputs, {m} inputs")
        if len(s.soft_limits) != ns:
            raise ValueError(f"soft_limits has {len(s.soft_limits)} entries, the model {ns} soft outputs")
        ts, hp, hu = s.sample_time_s, s.prediction_horizon, s.control_horizon
        Ad, Bboth = discretize(model.A, np.hstack([model.B, model.B_d]), ts)
        Bd, Bdd = Bboth[:, :m], Bboth[:, m:]
        self.model, self.Ad, self.Bd, self.Bdd = model, Ad, Bd, Bdd
        self.n, self.m, self.nd, self.ny, self.ns, self.p = n, m, nd, ny, ns, p
        self._hp, self._hu = hp, hu
        nx, nu = n * hp, m * hu
        nz = nx + nu + 1
        self._nz, self._nx, self._nu = nz, nx, nu
        ix = lambda k: k * n  # noqa: E731 - column of x_{k+1}
        iu = lambda j: nx + j * m  # noqa: E731 - column of u_j
        ieps = nz - 1

        Qy = np.diag(np.square(s.output_weights))
        Ru = np.diag(np.square(s.input_weights))
        Sdu = np.diag(np.square(s.input_rate_weights))
        if s.terminal_cost:
            Qx = model.C_y.T @ Qy @ model.C_y + 1e-6 * np.eye(n)
            P_term = scipy.linalg.solve_discrete_are(Ad, Bd, Qx, Ru + Sdu + 1e-6 * np.eye(m))
        else:
            P_term = np.zeros((n, n))
        self.P_terminal = P_term
        Qstate = model.C_y.T @ Qy @ model.C_y
        # how many prediction steps use each u_j (the last one is held to the end)
        uses = np.array([1] * (hu - 1) + [hp - hu + 1], dtype=float)

        # ---- cost 0.5 z' P z + q' z, P = 2 W (upper triangle, fixed pattern)
        P_entries: dict[tuple[int, int], float] = {}

        def add_p(r0: int, c0: int, block: np.ndarray) -> None:
            for i in range(block.shape[0]):
                for j in range(block.shape[1]):
                    if r0 + i <= c0 + j:
                        key = (r0 + i, c0 + j)
                        P_entries[key] = P_entries.get(key, 0.0) + 2.0 * block[i, j]

        for k in range(hp):
            add_p(ix(k), ix(k), Qstate + (P_term if k == hp - 1 else 0.0) + 1e-9 * np.eye(n))
        for j in range(hu):
            rate_diag = Sdu * (2.0 if j < hu - 1 else 1.0)  # (u_j - u_{j-1})^2 and (u_{j+1} - u_j)^2
            add_p(iu(j), iu(j), Ru * uses[j] + rate_diag + 1e-9 * np.eye(m))
            if j > 0:
                add_p(iu(j - 1), iu(j), -Sdu)
        add_p(ieps, ieps, np.array([[s.slack_weight]]))
        self._P_pattern = sorted(P_entries)
        P_values = np.array([P_entries[k] for k in self._P_pattern])

        # ---- constraints, fixed pattern: dynamics, input box, rate, soft upper, soft lower, eps >= 0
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
                    A_entries.append((row + i, ieps, sign))
                row += ns
        A_entries.append((row, ieps, 1.0))
        row += 1
        n_rows = row
        self._n_rows = n_rows

        # ---- per-step vectors: fixed parts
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
        # q = Mq @ [r; r_rate; x_s; u_t; u_prev] + q_eps
        k_steps = np.arange(1, hp + 1)
        Mq = np.zeros((nz, ny + ny + n + m + m))
        CtQ = model.C_y.T @ Qy
        for k in range(hp):
            Mq[ix(k):ix(k) + n, :ny] = -2.0 * CtQ
            Mq[ix(k):ix(k) + n, ny:2 * ny] = -2.0 * CtQ * (k_steps[k] * ts)
        Mq[ix(hp - 1):ix(hp - 1) + n, 2 * ny:2 * ny + n] = -2.0 * P_term
        for j in range(hu):
            Mq[iu(j):iu(j) + m, 2 * ny + n:2 * ny + n + m] = -2.0 * Ru * uses[j]
        Mq[iu(0):iu(0) + m, 2 * ny + n + m:] = -2.0 * Sdu
        self._Mq = Mq
        self._q_eps = s.slack_linear_weight
        self._soft_mask = slice(self._rows_soft, self._rows_soft + 2 * nsoft)

        # estimator: steady-state Kalman filter on [x; d]
        Aa = np.block([[Ad, Bdd], [np.zeros((nd, n)), np.eye(nd)]])
        Ca = np.hstack([model.C_meas, np.zeros((p, nd))])
        Qn = np.diag(s.process_noise) if s.process_noise else np.diag([1e-4] * n + [1e-3] * nd)
        Rn = np.diag(s.measurement_noise) if s.measurement_noise else np.diag([1e-4] * p)
        obs = np.vstack([np.hstack([np.eye(n) - Ad, -Bdd]), np.hstack([model.C_meas, np.zeros((p, nd))])])
        if np.linalg.matrix_rank(obs) < n + nd:
            raise ValueError("the disturbance model is not detectable from the measured outputs")
        Pk = scipy.linalg.solve_discrete_are(Aa.T, Ca.T, Qn, Rn)
        self.L = Pk @ Ca.T @ np.linalg.inv(Ca @ Pk @ Ca.T + Rn)
        self.Aa, self.Ba, self.Ca = Aa, np.vstack([Bd, np.zeros((nd, m))]), Ca
        self._target_pinv = np.linalg.pinv(np.block([[np.eye(n) - Ad, -Bd], [model.C_y, np.zeros((ny, m))]]))
        # Per-step work folded into constant matrices (all linear in the estimate, the reference and
        # u_prev): measurement update, steady-state target, gradient and dynamics bounds.
        self._E_prior = np.eye(n + nd) - self.L @ Ca  # est = E_prior x_hat + L y
        T_d = self._target_pinv @ np.vstack([Bdd, np.zeros((ny, nd))])  # [x_s; u_t] = T_d d + T_r r
        T_r = self._target_pinv @ np.vstack([np.zeros((n, ny)), np.eye(ny)])
        Mq_r, Mq_rate = Mq[:, :ny], Mq[:, ny:2 * ny]
        Mq_target, Mq_u = Mq[:, 2 * ny:2 * ny + n + m], Mq[:, 2 * ny + n + m:]
        self._Q_r = Mq_r + Mq_target @ T_r
        self._Q_rate = Mq_rate
        self._Q_est = np.hstack([np.zeros((nz, n)), Mq_target @ T_d])
        self._Q_u = Mq_u
        dyn = np.zeros((n * hp, n + nd))  # dynamics rows' bound: A x0 on the first block, Bd d on all
        dyn[:n, :n] = Ad
        dyn[:, n:] = np.tile(Bdd, (hp, 1))
        self._dyn_bounds = dyn

        A_pattern = [(r, c) for r, c, _ in A_entries]
        A_values = np.array([v for _, _, v in A_entries])
        if self._solver is None:
            self._P_csc, self._P_perm = _pattern_csc(self._P_pattern, P_values, (nz, nz))
            self._A_csc, self._A_perm = _pattern_csc(A_pattern, A_values, (n_rows, nz))
            self._A_pattern = A_pattern
            self._solver = osqp.OSQP()
            self._solver.setup(P=self._P_csc, q=np.zeros(nz), A=self._A_csc, l=self._l0.copy(), u=self._u0.copy(),
                               verbose=False, warm_starting=True, polishing=False, eps_abs=1e-4, eps_rel=1e-4,
                               max_iter=s.max_iterations, check_termination=5, adaptive_rho=True)
            # The extension object behind osqp.OSQP: the same solver and data, without the
            # wrapper's per-call bookkeeping (a result namespace, a deprecation warning, bound
            # clipping), which cost about twice the solve itself on this problem size.
            self._ext = self._solver._solver
            infinity = self._solver.constant("OSQP_INFTY")
            self._solved_value = osqp.SolverStatus.OSQP_SOLVED
            np.clip(self._l0, -infinity, infinity, out=self._l0)
            np.clip(self._u0, -infinity, infinity, out=self._u0)
        else:
            if A_pattern != self._A_pattern:
                raise ValueError("model update changed the constraint pattern (dimensions differ)")
            self._A_csc.data[:] = A_values[self._A_perm]
            self._P_csc.data[:] = P_values[self._P_perm]
            self._solver.update(Px=self._P_csc.data, Ax=self._A_csc.data)
            infinity = self._solver.constant("OSQP_INFTY")
            np.clip(self._l0, -infinity, infinity, out=self._l0)
            np.clip(self._u0, -infinity, infinity, out=self._u0)

    # ------------------------------------------------------------------ run time
    def reset(self) -> None:
        self.x_hat = np.zeros(self.n + self.nd)  # a priori estimate of [x; d]
        self.initialized = False
        self.u_prev = np.zeros(self.m)
        self.plan: np.ndarray | None = None
        self.plan_index = 0
        self.failures = 0

    def step(self, y_meas: np.ndarray, reference: np.ndarray, reference_rate: np.ndarray | None = None) -> MpcResult:
        """One control step from a measurement (deviation from trim) to the input to apply now.

        Parameters
        ----------
        y_meas : array, shape (p,)
            Measured outputs, deviation from trim.
        reference : array, shape (ny,)
            Controlled-output reference now.
        reference_rate : array, shape (ny,), optional
            Its rate over the horizon (a ramp reference) [units/s].
        """
        start = time.perf_counter()
        if not self.initialized:
            # start the estimate at the first measurement (unmeasured states 0, no disturbance)
            self.x_hat = np.concatenate([np.linalg.pinv(self.model.C_meas) @ y_meas, np.zeros(self.nd)])
            self.initialized = True
        est = self._E_prior @ self.x_hat + self.L @ y_meas
        q = self._Q_r @ reference + self._Q_est @ est + self._Q_u @ self.u_prev
        if reference_rate is not None:
            q += self._Q_rate @ reference_rate
        q[-1] = self._q_eps
        lo, up = self._l0.copy(), self._u0.copy()
        rb, r0, m = self._rows_box, self._rows_rate, self.m
        lo[:rb] = up[:rb] = self._dyn_bounds @ est
        lo[r0:r0 + m] += self.u_prev
        up[r0:r0 + m] += self.u_prev
        self._ext.update_data_vec(q=q, l=lo, u=up)
        if self.plan is None:  # a cold start (no warm start yet) may take longer; it happens once
            self._solver.update_settings(max_iter=10 * self.settings.max_iterations)
            self._ext.solve()
            self._solver.update_settings(max_iter=self.settings.max_iterations)
        else:
            self._ext.solve()
        info = self._ext.info
        status = info.status
        x = self._ext.solution.x
        solved = info.status_val == self._solved_value and math.isfinite(float(x.sum()))
        fallback = ""
        if solved:
            plan = x[self._nx:self._nx + self._nu].reshape(self._hu, self.m).copy()
            self.plan, self.plan_index = plan, 0
            u = plan[0]
            slack = max(0.0, float(x[-1]))
            act = int(np.count_nonzero(np.abs(self._ext.solution.y[self._rows_box:]) > 1e-7))
        else:
            self.failures += 1
            slack, act = math.nan, 0
            if self.plan is not None and self.plan_index + 1 < self._hu:
                self.plan_index += 1
                u = self.plan[self.plan_index]
                fallback = "shifted_plan"
            else:
                u = self.u_prev.copy()
                fallback = "hold"
        model = self.model
        u = np.minimum(np.maximum(u, np.maximum(model.u_min, self.u_prev - model.du_max)),
                       np.minimum(model.u_max, self.u_prev + model.du_max))
        if not math.isfinite(float(u.sum())):
            u, fallback = self.u_prev.copy(), "hold"
        self.x_hat = self.Aa @ est + self.Ba @ u
        self.u_prev = u
        elapsed = (time.perf_counter() - start) * 1e6
        return MpcResult(u=u, status=status, solved=solved, iterations=int(info.iter), solve_time_us=elapsed,
                         max_slack=slack, active_constraints=act, fallback=fallback)


def _pattern_csc(pattern: list[tuple[int, int]], values: np.ndarray, shape: tuple[int, int]):
    """A CSC matrix holding exactly ``pattern`` (explicit zeros kept) and the permutation from
    pattern order to CSC storage order, so that later values can be written in place."""
    rows = np.array([r for r, _ in pattern])
    cols = np.array([c for _, c in pattern])
    tags = np.arange(1, len(pattern) + 1, dtype=float)
    tagged = sp.csc_matrix((tags, (rows, cols)), shape=shape)
    tagged.sort_indices()
    perm = tagged.data.astype(int) - 1
    matrix = sp.csc_matrix((values[perm], tagged.indices.copy(), tagged.indptr.copy()), shape=shape)
    return matrix, perm
