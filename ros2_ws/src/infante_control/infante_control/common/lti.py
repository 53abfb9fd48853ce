"""Small linear-systems helpers shared by both controllers (numpy/scipy, no rclpy)."""

from __future__ import annotations

import numpy as np
import scipy.linalg


def zoh_discretize(A: np.ndarray, B: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretization by the matrix exponential of the augmented matrix.

    Parameters
    ----------
    A : array, shape (n, n)
        Continuous-time state matrix [1/s].
    B : array, shape (n, m)
        Continuous-time input matrix.
    ts : float
        Sample time [s].

    Returns
    -------
    Ad : array, shape (n, n)
    Bd : array, shape (n, m)

    Examples
    --------
    An integrator sampled at 0.1 s:

    >>> Ad, Bd = zoh_discretize(np.zeros((1, 1)), np.ones((1, 1)), 0.1)
    >>> float(Ad[0, 0]), round(float(Bd[0, 0]), 12)
    (1.0, 0.1)
    """
    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A
    big[:n, n:] = B
    e = scipy.linalg.expm(big * ts)
    return e[:n, :n], e[:n, n:]
