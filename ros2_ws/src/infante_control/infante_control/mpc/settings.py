"""The MPC's settings and the plant model it is given: plain data that check themselves (no rclpy).

:class:`MpcSettings` is one loop's tuning (horizons, the seed's weights, soft limits, the QP's form,
solver and tolerances, the estimator's noise); :class:`PlantModel` a continuous-time linear model in
deviation from trim with its output maps and input bounds. Both raise
:class:`~infante_core.errors.InputError` naming the field at construction. :func:`from_mapping`
reads either from a YAML mapping (the presets file), naming an unknown or a missing field.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from infante_core.errors import InputError

QP_FORMS = ("condensed", "sparse")
#: "daqp": a dual active-set solver on the dense condensed QP (exact, warm-started from the last
#: working set); "osqp": ADMM to the tolerances below (either QP form).
QP_SOLVERS = ("daqp", "osqp")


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
        ``|y_soft|`` <= limit, one per row of ``C_soft`` [output units].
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


def from_mapping(cls, raw, where: str):
    """``cls(**raw)`` from a YAML mapping (lists become tuples of floats); errors name ``where`` and the field.

    Examples
    --------
    >>> from_mapping(MpcSettings, {"sample_time_s": 0.1, "horizon": 10}, "preset 'x'.vertical")
    Traceback (most recent call last):
    ...
    infante_core.errors.InputError: preset 'x'.vertical: unknown field(s) ['horizon'] (known: ...)
    >>> from_mapping(MpcSettings, {"sample_time_s": 0.1}, "preset 'x'.vertical")
    Traceback (most recent call last):
    ...
    infante_core.errors.InputError: preset 'x'.vertical: missing field(s) ['prediction_horizon', ...]
    """
    if not isinstance(raw, dict):
        raise InputError(f"{where} must be a mapping, got {raw!r}")
    fields = dataclasses.fields(cls)
    known = {f.name for f in fields}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise InputError(f"{where}: unknown field(s) {unknown} (known: {', '.join(sorted(known))})")
    required = [f.name for f in fields
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [name for name in required if name not in raw]
    if missing:
        raise InputError(f"{where}: missing field(s) {missing}")
    values = {}
    for key, value in raw.items():
        if isinstance(value, list):
            try:
                value = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise InputError(f"{where}.{key} must be a list of numbers, got {value!r}") from None
        values[key] = value
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: {exc}") from exc
