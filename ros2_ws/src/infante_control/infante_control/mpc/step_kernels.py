"""The MPC step's arithmetic around the QP solve, written once and compiled with numba (numpy, no rclpy).

:class:`infante_control.mpc.linear_mpc.LinearMpc` poses each step's QP with :func:`pose`, takes
the measured fins with :func:`measured_input`, and turns a solution into the input it applies with
:func:`finish`; every input it applies, solved or not, passes :func:`clamp_input`. One call each
instead of a dozen small numpy calls (about 45 us of Python a step against DAQP's 6 us of solving).
The sums run row by row, left to right. The tests hold them to different methods: the plan to the
minimizer of eq. (19) written out by hand (``tests/test_mpc_cost.py``), the input to its limits
(``tests/test_limits.py``, ``tests/test_mpc.py``). Cached on disk like the plant's kernels
(``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def clamp_input(u, u_prev, lo, hi, du):
    """The input within its rate limit ``du`` from ``u_prev`` and, above all, within its box [lo, hi].

    The box wins over the rate limit: an input held from a ``u_prev`` outside the box (which no
    actuator reaches) comes back inside it, never ``u_prev + du``. A ``u_prev`` that is not finite
    sets no rate limit. Every input :meth:`LinearMpc.step` applies (plan, shifted plan, hold) ends here.

    Examples
    --------
    >>> import numpy as np
    >>> lim = (np.array([-0.4]), np.array([0.4]), np.array([0.1]))
    >>> clamp_input(np.array([0.5]), np.array([0.0]), *lim)
    array([0.1])
    >>> clamp_input(np.array([-1e6]), np.array([-1e6]), *lim)
    array([-0.4])
    """
    out = np.empty(u.shape[0])
    for i in range(u.shape[0]):
        v = u[i]
        p = u_prev[i]
        if math.isfinite(p):
            v = min(max(v, p - du[i]), p + du[i])
        out[i] = min(max(v, lo[i]), hi[i])
    return out


@njit(cache=True, nogil=True)
def next_estimate(next_prior, Ba, u):
    """The next a priori estimate: ``next_prior + Ba u`` (``next_prior``: the part the input does not move)."""
    x_next = next_prior.copy()
    for r in range(x_next.shape[0]):
        total = 0.0
        for c in range(u.shape[0]):
            total += Ba[r, c] * u[c]
        x_next[r] += total
    return x_next


@njit(cache=True, nogil=True)
def measured_input(u_applied, u_prev, x_hat, Ba, u_min, u_max):
    """The estimate and previous input after the inputs the plant actually got.

    ``u_applied`` clipped to [u_min, u_max] (no actuator goes beyond them), and the a priori
    estimate moved by ``Ba (u_applied - u_prev)``. Returns (x_hat, u_prev, taken): new arrays, or the
    same ones and False when ``u_applied`` is not finite (it is then ignored).
    """
    m = u_applied.shape[0]
    for i in range(m):
        if not math.isfinite(u_applied[i]):
            return x_hat, u_prev, False
    u = np.empty(m)
    for i in range(m):
        u[i] = min(max(u_applied[i], u_min[i]), u_max[i])
    x = x_hat.copy()
    for r in range(x.shape[0]):
        total = 0.0
        for c in range(m):
            total += Ba[r, c] * (u[c] - u_prev[c])
        x[r] += total
    return x, u, True


@njit(cache=True, nogil=True)
def _put(w, k, part):
    """``part`` into ``w`` from index ``k``; returns the index after it."""
    for i in range(part.shape[0]):
        w[k + i] = part[i]
    return k + part.shape[0]


@njit(cache=True, nogil=True)
def pose(M, w, x_hat, y_meas, reference, reference_rate, u_prev, out):
    """``w = [x_hat; y_meas; reference; reference_rate; u_prev; 1]`` and ``out = M w`` (q, l, u, next)."""
    k = _put(w, 0, x_hat)
    k = _put(w, k, y_meas)
    k = _put(w, k, reference)
    k = _put(w, k, reference_rate)
    _put(w, k, u_prev)
    for r in range(M.shape[0]):
        total = 0.0
        for c in range(M.shape[1]):
            total += M[r, c] * w[c]
        out[r] = total


@njit(cache=True, nogil=True)
def finish(solution, duals, offset, hu, m, slack_scale, u_prev, u_lo, u_hi, du_max, next_prior, Ba):
    """A solved QP's plan, applied input, slack, active rows and the next a priori estimate.

    ``plan`` is the (hu, m) block of ``solution`` from ``offset``; the input its first row through
    :func:`clamp_input`; the slack ``max(0, e * slack_scale)`` from the last variable; the active
    rows those with a multiplier above 1e-7; the next prior :func:`next_estimate`. Returns (code,
    plan, u, slack, active, x_next); code 0: done; 1: the plan or the input is not finite (the
    caller falls back as for an unsolved QP).
    """
    plan = np.empty((hu, m))
    for j in range(hu):
        for i in range(m):
            v = solution[offset + j * m + i]
            if not math.isfinite(v):
                return 1, plan, np.zeros(m), 0.0, 0, next_prior
            plan[j, i] = v
    u = clamp_input(plan[0], u_prev, u_lo, u_hi, du_max)
    for i in range(m):
        if not math.isfinite(u[i]):
            return 1, plan, u, 0.0, 0, next_prior
    slack = max(0.0, solution[solution.shape[0] - 1] * slack_scale)
    active = 0
    for i in range(duals.shape[0]):
        if abs(duals[i]) > 1e-7:
            active += 1
    return 0, plan, u, slack, active, next_estimate(next_prior, Ba, u)
