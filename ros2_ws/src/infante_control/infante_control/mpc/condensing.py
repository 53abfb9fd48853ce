"""Condensing: the predicted states eliminated from the MPC's sparse QP with its dynamics rows (numpy).

The sparse QP (:mod:`~infante_control.mpc.formulation`) has ``z = [x; v]``, ``v = [u; e]``, and
the dynamics rows ``E_x x + E_v v = b`` (b: ``A x0 + B_d d`` on the first block, ``B_d d`` on the
others). So ``z = T v + G b`` with ``T = [-E_x^-1 E_v; I]``, ``G = [E_x^-1; 0]``, and the QP in v has
the Hessian ``T' P T``, the gradient ``T'(q + P G b)`` and the rows ``A_rest T v`` bounded by
``l - A_rest G b`` and ``u - A_rest G b``: Hu m + 1 variables (7 for the depth loop instead of
87), each ADMM iteration about a quarter of the sparse one's, the iteration counts similar once
the QP is well scaled. The rows' matrix is given on its *structural* pattern (causality: x_{k+1}
depends on u_j for j <= k only), so any model of the same dimensions has the same pattern and a
model update writes values in place. Reference: Maciejowski (2002), ch. 3.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from infante_control.mpc.formulation import SparseQp


@dataclasses.dataclass(frozen=True)
class CondensedQp:
    """``z = T v + G b``; the sparse Hessian ``P_full`` and the non-dynamics rows ``A_rest``; the QP in v.

    ``P_pattern``/``P_values``: the condensed Hessian's upper triangle (dense); ``A_pattern``/
    ``A_values``: its rows on the structural pattern.
    """

    T: np.ndarray
    G: np.ndarray
    P_full: np.ndarray
    A_rest: np.ndarray
    P_pattern: list[tuple[int, int]]
    P_values: np.ndarray
    A_pattern: list[tuple[int, int]]
    A_values: np.ndarray

    @property
    def hessian(self) -> np.ndarray:
        """The condensed Hessian T' P T (full, symmetric)."""
        return self.T.T @ self.P_full @ self.T


def condense(qp: SparseQp) -> CondensedQp:
    """Eliminate the predicted states of ``qp`` (see the module docstring)."""
    d = qp.dims
    nz, nx, rb, n_rows = d.nz, d.nx, qp.rows.box, qp.rows.count
    P_upper = np.zeros((nz, nz))
    for (r, c), v in zip(qp.P_pattern, qp.P_values):
        P_upper[r, c] = v
    P_full = P_upper + np.triu(P_upper, 1).T
    A_full = np.zeros((n_rows, nz))
    A_struct = np.zeros((n_rows, nz), dtype=bool)
    for (r, c), v in zip(qp.rows.pattern, qp.rows.values):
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
    return CondensedQp(T, G, P_full, A_rest, P_pattern, np.array([H[i, j] for i, j in P_pattern]), A_qp_pattern,
                       np.array([A_qp[i, j] for i, j in A_qp_pattern]))
