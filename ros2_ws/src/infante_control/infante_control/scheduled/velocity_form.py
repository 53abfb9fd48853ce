"""Gain-scheduled controllers in velocity form (numpy, no rclpy).

After Kaminer, Pascoal, Khargonekar & Coleman, Automatica 31(1), 1995 (the seed's ref. [21]).

A point design (see :mod:`infante_control.design.bank_design`) is the LTI controller

    x_int' = e,   x_f' = -wf x_f + wf (K_y y + K_i x_int + K_f x_f),   u = x_f

(e the tracked error, y the measurements, u the actuator command). Its velocity form
differentiates the measurements, keeps the integral channel on e, and integrates at the
output:

    eta' = (-wf I + wf K_f) eta + wf K_y y' + wf K_i e,   u' = eta

With constant gains both realizations have the same transfer function from (y, e) to u.
Scheduled on the forward speed, the gains multiply y' and e, which vanish at every
equilibrium: the output integrator supplies the trim fin deflections by itself (no trim
value is fed forward), and the linearization of the scheduled controller about any
equilibrium is the point design at that speed (the "linearization property").

Discrete implementation at the sample time Ts: y' = (y_k - y_{k-1}) / Ts, and the [eta; u]
system discretized exactly (zero-order hold) on a fine speed grid, interpolated linearly.
Anti-windup: u is clipped to the fin limits and eta to the rate limit; while u sits at a
limit, the integrator's input (e) is cut in the direction that pushes further; e itself is
saturated to ``error_limit`` (a bounded integrator input limits the commanded depth rate in
large manoeuvres such as the seed's 200 m dive; ``math.inf`` leaves an error unsaturated).

The sample is written once, :func:`loop_step`, in the subset of Python that numba compiles, and
flown compiled. Its tests hold it to what a different method gives (the dense matrix product of
the discretized system while nothing saturates, the LTI point design at a frozen speed) and to
each limit's behaviour (box, rate, the move scaled as one, anti-windup), not to a second copy.
"""

from __future__ import annotations

import numpy as np
from infante_core.errors import InputError
from numba import njit

from infante_control.common.lti import zoh_discretize
from infante_control.scheduled.bank import interpolate_gain

#: The discretized grid of a loop, shared by every loop of the process with the same points, sizes,
#: filter, sample time and grid (a campaign builds an autopilot per run from the same bank; the
#: ~300 matrix exponentials cost about 20 ms). Read-only arrays: a write would be a bug.
_GRID_CACHE: dict[bytes, tuple[np.ndarray, list[np.ndarray]]] = {}
_GRID_CACHE_SIZE = 16


def _grid_key(points: list[dict], *numbers) -> bytes:
    """A key that changes with any number of the points (speed, K, filter) or of the loop's arguments."""
    parts = [repr(numbers).encode()]
    for p in points:
        parts += [repr((p["speed"], p.get("filter_rad_s"))).encode(), np.asarray(p["K"], dtype=float).tobytes()]
    return b"\0".join(parts)


def split_gain(K: np.ndarray, n_meas: int, m: int, n_int: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K = [K_y (m x n_meas), K_i (m x n_int), K_f (m x m)] as in the SOF measurement order."""
    return K[:, :n_meas], K[:, n_meas:n_meas + n_int], K[:, n_meas + n_int:n_meas + n_int + m]


def velocity_matrices(K: np.ndarray, n_meas: int, m: int, wf: float, n_int: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Continuous [eta; u] dynamics: d/dt [eta; u] = A [eta; u] + B [y'; e] (e: the n_int errors)."""
    K_y, K_i, K_f = split_gain(K, n_meas, m, n_int)
    A = np.zeros((2 * m, 2 * m))
    A[:m, :m] = -wf * np.eye(m) + wf * K_f
    A[m:, :m] = np.eye(m)
    B = np.zeros((2 * m, n_meas + n_int))
    B[:m, :n_meas] = wf * K_y
    B[:m, n_meas:] = wf * K_i
    return A, B


def original_matrices(K: np.ndarray, n_meas: int, m: int, wf: float, n_int: int = 1) -> tuple[np.ndarray, ...]:
    """The point design's own realization: x = [x_int; x_f], inputs [y; e], output u = x_f."""
    K_y, K_i, K_f = split_gain(K, n_meas, m, n_int)
    A = np.zeros((n_int + m, n_int + m))
    A[n_int:, :n_int] = wf * K_i
    A[n_int:, n_int:] = -wf * np.eye(m) + wf * K_f
    B = np.zeros((n_int + m, n_meas + n_int))
    B[:n_int, n_meas:] = np.eye(n_int)
    B[n_int:, :n_meas] = wf * K_y
    C = np.hstack([np.zeros((m, n_int)), np.eye(m)])
    return A, B, C


def _check_loop_arguments(points, n_meas, m, n_int, sample_time_s, u_limit, rate_limit, error_limits, grid_step):
    """Refuse what would fly wrongly, naming the argument, the value and what was expected."""
    def positive(name, value):
        if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
            raise InputError(f"VelocityFormLoop: {name} must be a finite number > 0, got {value!r}")

    for name, value in (("sample_time_s", sample_time_s), ("u_limit", u_limit), ("rate_limit", rate_limit),
                        ("grid_step", grid_step)):
        positive(name, value)
    for i, value in enumerate(error_limits):
        if not (isinstance(value, (int, float)) and value > 0):  # math.inf: that error is not saturated
            raise InputError(f"VelocityFormLoop: error_limit[{i}] must be a number > 0 (inf: none), got {value!r}")
    if not points:
        raise InputError("VelocityFormLoop: points is empty (no design point to schedule)")
    speeds = [p.get("speed") for p in points]
    if any(not isinstance(v, (int, float)) or not np.isfinite(v) for v in speeds) or speeds != sorted(set(speeds)):
        raise InputError(f"VelocityFormLoop: the points' speeds must be finite and strictly increasing, got {speeds}")
    shape = (m, n_meas + n_int + m)
    for p in points:
        K = np.asarray(p.get("K"), dtype=float)
        if K.shape != shape or not np.all(np.isfinite(K)):
            raise InputError(f"VelocityFormLoop: K at {p['speed']} m/s must be a finite {shape[0]}x{shape[1]} matrix "
                             f"([K_y, K_i, K_f]), got shape {K.shape}")


@njit(cache=True, nogil=True)
def loop_step(M, x, m, n_meas, y, y_prev, has_prev, ts, errors, error_limits, lim, rate, ff, ff_prev):
    """One sample of a velocity-form loop, in place on ``x`` = [eta; u; y'; e]; returns whether it saturated.

    In order: the feed-forward's change (``ff - ff_prev``, both empty without one) added to the
    command sent last; the measurements' derivative ``(y - y_prev) / ts`` (0 on the first sample,
    ``has_prev`` False); the errors saturated to ``error_limits``; the update ``M @ x`` (a
    row-by-column sum); the anti-windup (the integrators' input cut when the new command passes a
    stop in the direction eta pushes); the move scaled as one so that no fin passes its stop (the
    fins' combination kept); then per fin the rate ``rate`` [rad/s] and box ``lim`` [rad] from the
    command sent last, eta zeroed on a clipped fin.

    Parameters
    ----------
    M : array, shape (2 m, 2 m + n_meas + n_int)
        The discretized [eta; u] update at the scheduled speed (:meth:`VelocityFormLoop.matrix`).
    x : array, shape (2 m + n_meas + n_int,)
        The loop's state, updated in place.
    y, y_prev : arrays, shape (n_meas,)
        The measurements now and at the last sample.
    errors, error_limits : arrays, shape (n_int,)
        The integrated errors and their saturation (``inf``: none).
    ff, ff_prev : arrays, shape (m,) or (0,)
        The feed-forward now and at the last sample (empty: none).
    """
    u_applied = x[m:2 * m].copy()  # the last command sent: the rate limit is from it
    for i in range(ff.shape[0]):
        x[m + i] += ff[i] - ff_prev[i]
    n_int = errors.shape[0]
    for i in range(n_meas):
        x[2 * m + i] = (y[i] - y_prev[i]) / ts if has_prev else 0.0
    any_error = False
    for i in range(n_int):
        e = min(max(errors[i], -error_limits[i]), error_limits[i])
        x[2 * m + n_meas + i] = e
        any_error = any_error or e != 0.0
    new = _small_product(M, x)
    if any_error:
        pushes = False
        for i in range(m):
            if (new[m + i] > lim and new[i] > 0) or (new[m + i] < -lim and new[i] < 0):
                pushes = True
        if pushes:
            for i in range(n_int):
                x[2 * m + n_meas + i] = 0.0
            new = _small_product(M, x)
    saturated = False
    if m > 1:
        scale = 1.0
        for i in range(m):
            step_i = new[m + i] - u_applied[i]
            room = (lim - u_applied[i]) if step_i > 0 else (-lim - u_applied[i])
            if abs(step_i) > 1e-15 and abs(step_i) > abs(room):
                scale = min(scale, max(room / step_i, 0.0))
        if scale < 1.0:
            for i in range(m):
                new[m + i] = u_applied[i] + scale * (new[m + i] - u_applied[i])
            saturated = True
    for i in range(m):
        u_old = u_applied[i]
        eta_i = min(max(new[i], -rate), rate)
        u_i = min(max(new[m + i], -lim, u_old - rate * ts), lim, u_old + rate * ts)
        if u_i != new[m + i]:
            saturated, eta_i = True, 0.0
        x[i], x[m + i] = eta_i, u_i
    return saturated


@njit(cache=True, nogil=True)
def _small_product(M, x):
    """M @ x summed row by row, left to right."""
    out = np.zeros(M.shape[0])
    for r in range(M.shape[0]):
        total = 0.0
        for c in range(M.shape[1]):
            total += M[r, c] * x[c]
        out[r] = total
    return out


class VelocityFormLoop:
    """One scheduled loop (vertical or heading) in velocity form.

    Parameters
    ----------
    points : list of dict
        Point designs (``speed`` [m/s], ``K``) from the bank.
    n_meas, m : int
        Number of measurements and of actuators.
    filter_rad_s : float or None
        Shaping-filter bandwidth used in the design [rad/s]; None: each point's own
        ``filter_rad_s``, interpolated on speed like the gain.
    sample_time_s : float
    u_limit, rate_limit : float
        Actuator deflection [rad] and rate [rad/s] limits.
    error_limit : float or sequence of float
        Saturation of each integrated error [its unit]; ``math.inf`` for none.
    grid_step : float
        Speed grid for the discretized matrices [m/s].
    """

    def __init__(self, points: list[dict], n_meas: int, m: int, filter_rad_s: float, sample_time_s: float,
                 u_limit: float, rate_limit: float, error_limit, grid_step: float = 0.01, n_int: int = 1):
        self.points, self.n_meas, self.m, self.n_int = points, n_meas, m, n_int
        limits = [error_limit] * n_int if np.isscalar(error_limit) else list(error_limit)
        if len(limits) != n_int:
            raise InputError(f"error_limit needs {n_int} entries, got {error_limit!r}")
        _check_loop_arguments(points, n_meas, m, n_int, sample_time_s, u_limit, rate_limit, limits, grid_step)
        self.error_limits = [float(v) for v in limits]
        self._error_limits = np.array(self.error_limits)
        self.ts, self.wf = sample_time_s, filter_rad_s
        self.u_limit, self.rate_limit, self.error_limit = u_limit, rate_limit, error_limit
        self._u_limit, self._rate_limit = float(u_limit), float(rate_limit)
        self.grid_step = grid_step
        key = _grid_key(points, n_meas, m, n_int, filter_rad_s, sample_time_s, grid_step)
        cached = _GRID_CACHE.get(key)
        if cached is None:
            lo, hi = points[0]["speed"], points[-1]["speed"]
            grid = np.round(np.arange(lo, hi + 1e-9, grid_step), 6)
            mats = [zoh_discretize(*velocity_matrices(interpolate_gain(points, float(s)), n_meas, m,
                                                      self.filter_at(float(s)), n_int), sample_time_s)
                    for s in grid]
            # one matrix per grid speed acting on [eta; u; y'; e]: new [eta; u] = M @ that
            matrices = [np.hstack([a, b]) for a, b in mats]
            for array in [grid, *matrices]:
                array.flags.writeable = False
            if len(_GRID_CACHE) >= _GRID_CACHE_SIZE:
                _GRID_CACHE.pop(next(iter(_GRID_CACHE)))
            cached = _GRID_CACHE[key] = (grid, matrices)
        self.grid, self._M = cached[0], list(cached[1])
        self._grid0 = float(self.grid[0])
        self._no_feedforward = np.zeros(0)
        self.reset()

    def filter_at(self, speed: float) -> float:
        """The shaping filter's bandwidth flown at ``speed`` [rad/s]."""
        return float(self.wf) if self.wf is not None else interpolate_gain(self.points, speed, "filter_rad_s")

    def reset(self, u0: np.ndarray | None = None) -> None:
        """Zero the controller state; ``u0`` [rad] presets the held actuator command."""
        self._x = np.zeros(2 * self.m + self.n_meas + self.n_int)  # [eta; u; y'; e]
        if u0 is not None:
            self._x[self.m:2 * self.m] = u0
        self.y_prev: np.ndarray | None = None
        self.ff_prev: list[float] | None = None

    @property
    def u(self) -> np.ndarray:
        """The current actuator command [rad] (a copy)."""
        return self._x[self.m:2 * self.m].copy()

    def matrix(self, speed: float) -> np.ndarray:
        """The discrete [eta; u] update at ``speed`` (nearest grid point, 0.01 m/s; held beyond the ends)."""
        index = int(round((speed - self._grid0) / self.grid_step))
        return self._M[min(max(index, 0), len(self._M) - 1)]

    def step(self, speed: float, y: np.ndarray, error, feedforward=None) -> tuple[np.ndarray, bool]:
        """The actuator command for this sample; also whether it is saturated.

        ``error`` is the integrated error (a float), or one per integrator (a sequence).
        ``feedforward`` (one per actuator, optional) is added to the command: its change since
        the last sample shifts the loop's own last output, so the limits, the rate limit and the
        anti-windup act on the sum, and the integrators need not build it up.
        """
        m, x = self.m, self._x
        if feedforward is None:
            ff = ff_prev = self._no_feedforward
        else:
            ff = np.array(feedforward, dtype=float)
            ff_prev = np.zeros(m) if self.ff_prev is None else np.asarray(self.ff_prev, dtype=float)
            self.ff_prev = ff
        y = np.array(y, dtype=float)
        errors = np.array(error, dtype=float).reshape(-1)
        if y.shape != (self.n_meas,) or errors.shape != (self.n_int,) or ff.shape[0] not in (0, m):
            raise InputError(f"VelocityFormLoop.step: y, error and feedforward must have {self.n_meas}, {self.n_int} "
                             f"and {m} entries, got shapes {y.shape}, {errors.shape}, {ff.shape}")
        y_prev = self.y_prev
        has_prev = y_prev is not None
        saturated = loop_step(self.matrix(speed), x, m, self.n_meas, y,
                               np.asarray(y_prev, dtype=float) if has_prev else y, has_prev, self.ts, errors,
                               self._error_limits, self._u_limit, self._rate_limit, ff, ff_prev)
        self.y_prev = y
        return x[m:2 * m].copy(), saturated
