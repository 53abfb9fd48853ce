"""The MPC step's arithmetic around the QP solve, compiled with numba (numpy, no rclpy).

:class:`infante_control.mpc.linear_mpc.LinearMpc` keeps its numpy step as the reference
(``LinearMpc(..., compiled=False)``); these kernels do the same operations on the same float64
data in one call each, instead of a dozen small numpy calls (about 45 us of Python a step
against DAQP's 6 us of solving). The sums run row by row, left to right, where BLAS may group
them otherwise: the two paths agree to the last bits (tested to 1e-12 over whole runs,
``tests/test_mpc.py``). Cached on disk like the plant's kernels (``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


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

    ``plan`` is the (hu, m) block of ``solution`` from ``offset``; the input its first row within
    its rate limit from ``u_prev`` (when finite) and above all within its box (clamp_input's
    rule); the slack ``max(0, e * slack_scale)`` from the last variable; the active rows those
    with a multiplier above 1e-7; the next prior ``next_prior + Ba u``. Returns (code, plan, u,
    slack, active, x_next); code 0: done; 1: the plan is not finite (the caller falls back as for
    an unsolved QP); 2: the plan is finite but the input is not (the caller holds, as its
    reference does; only the plan is to be used).
    """
    plan = np.empty((hu, m))
    for j in range(hu):
        for i in range(m):
            v = solution[offset + j * m + i]
            if not math.isfinite(v):
                return 1, plan, np.zeros(m), 0.0, 0, next_prior
            plan[j, i] = v
    u = np.empty(m)
    for i in range(m):
        v = plan[0, i]
        p = u_prev[i]
        if math.isfinite(p):
            v = min(max(v, p - du_max[i]), p + du_max[i])
        u[i] = min(max(v, u_lo[i]), u_hi[i])
        if not math.isfinite(u[i]):
            return 2, plan, u, 0.0, 0, next_prior
    slack = max(0.0, solution[solution.shape[0] - 1] * slack_scale)
    active = 0
    for i in range(duals.shape[0]):
        if abs(duals[i]) > 1e-7:
            active += 1
    x_next = next_prior.copy()
    for r in range(x_next.shape[0]):
        total = 0.0
        for c in range(m):
            total += Ba[r, c] * u[c]
        x_next[r] += total
    return 0, plan, u, slack, active, x_next
