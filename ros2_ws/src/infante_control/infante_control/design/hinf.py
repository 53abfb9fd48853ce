"""H-infinity synthesis with LMIs: full order, and static output feedback by CCL.

Static output feedback (SOF) by cone complementarity linearization; numpy, scipy and cvxpy
(this module is design time only), no rclpy.

Generalized plant (continuous time)::

    x' = A x + B1 w + B2 u
    z  = C1 x + D11 w + D12 u
    y  = C2 x + D21 w            (D22 = 0)

A reduced-order controller whose dynamics are fixed in advance (integrators, shaping
filters) is appended to the plant, so that the design variable is a static gain
``u = K y`` on the augmented plant (the seed, sec. 6: "the reduced order output feedback
control problem can be converted into a static output feedback problem").

Existence (Gahinet & Apkarian, Int. J. Robust Nonlinear Control 4, 1994, Thm. 4.3; Iwasaki
& Skelton, Automatica 30(8), 1994): a controller of order k with ||T_zw||_inf < gamma exists
iff symmetric R, S satisfy

    [N_R 0; 0 I]' [[A R + R A', R C1', B1], [C1 R, -g I, D11], [B1', D11', -g I]] [N_R 0; 0 I] < 0
    [N_S 0; 0 I]' [[A' S + S A, S B1, C1'], [B1' S, -g I, D11'], [C1, D11, -g I]] [N_S 0; 0 I] < 0
    [[R, I], [I, S]] >= 0,   rank [[R, I], [I, S]] <= n + k

with N_R a basis of ker [B2', D12'] and N_S of ker [C2, D21]. Without the rank condition
the LMIs give the full-order optimum (a lower bound for every reduced order); for k = 0 the
rank condition is R S = I. Cone complementarity linearization (El Ghaoui, Oustry & Ait Rami,
IEEE TAC 42(8), 1997) handles it: minimize trace(R_j S + S_j R) over the LMIs, repeatedly;
at convergence trace(R S) = n and R = S^-1. K then follows from the bounded real lemma with
P = S fixed, which is an LMI in K. A V-K iteration (alternately P with K fixed and K with P
fixed, each minimizing gamma) polishes the result; gamma never increases along it.

Certificates are independent of the LMIs: closed-loop eigenvalues, and the H-infinity norm by
Hamiltonian bisection (Boyd, Balakrishnan & Kabamba, MCSS 2, 1989) and by a dense frequency sweep.
"""

from __future__ import annotations

import dataclasses
import math

import cvxpy as cp
import numpy as np
import scipy.linalg

SOLVER = "CLARABEL"
EPS = 1e-7


@dataclasses.dataclass(frozen=True)
class GeneralizedPlant:
    """A continuous-time generalized plant (A, B1, B2, C1, D11, D12, C2, D21), D22 = 0."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    C2: np.ndarray
    D21: np.ndarray

    @property
    def n(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def closed_loop(self, K: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(A_cl, B_cl, C_cl, D_cl) with u = K y."""
        return (self.A + self.B2 @ K @ self.C2, self.B1 + self.B2 @ K @ self.D21,
                self.C1 + self.D12 @ K @ self.C2, self.D11 + self.D12 @ K @ self.D21)


@dataclasses.dataclass(frozen=True)
class SofDesign:
    """A static output-feedback design and how it was obtained."""

    K: np.ndarray
    gamma_lmi: float  # the bound certified by the bounded real lemma LMI
    gamma_full_order: float  # full-order LMI optimum on the same plant (a lower bound)
    ccl_iterations: int
    vk_iterations: int


def _sym(m):
    """The symmetric part (m + m') / 2 of a matrix or a cvxpy expression."""
    return (m + m.T) / 2


def _solve(problem: cp.Problem) -> bool:
    """Solve; False when the solver fails or reports anything but an optimum."""
    try:
        problem.solve(solver=SOLVER)
    except cp.error.SolverError:
        return False
    return problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)


def _null(m: np.ndarray) -> np.ndarray:
    return scipy.linalg.null_space(m)


def _brl_blocks(A, B, C, D, P, g):
    """Bounded real lemma matrix for x' = A x + B w, z = C x + D w (cvxpy expressions)."""
    nw, nz = B.shape[1], C.shape[0]
    return cp.bmat([[A.T @ P + P @ A, P @ B, C.T],
                    [B.T @ P, -g * np.eye(nw), D.T],
                    [C, D, -g * np.eye(nz)]])


def _projected_lmis(gp: GeneralizedPlant, R, S, g):
    """The two projected LMIs of the existence theorem, as cvxpy constraints (< 0)."""
    nw, nz = gp.B1.shape[1], gp.C1.shape[0]
    NR = _null(np.hstack([gp.B2.T, gp.D12.T]))
    NS = _null(np.hstack([gp.C2, gp.D21]))
    TR = scipy.linalg.block_diag(NR, np.eye(nw))
    TS = scipy.linalg.block_diag(NS, np.eye(nz))
    MR = cp.bmat([[gp.A @ R + R @ gp.A.T, R @ gp.C1.T, gp.B1],
                  [gp.C1 @ R, -g * np.eye(nz), gp.D11],
                  [gp.B1.T, gp.D11.T, -g * np.eye(nw)]])
    MS = cp.bmat([[gp.A.T @ S + S @ gp.A, S @ gp.B1, gp.C1.T],
                  [gp.B1.T @ S, -g * np.eye(nw), gp.D11.T],
                  [gp.C1, gp.D11, -g * np.eye(nz)]])
    lr = TR.T @ MR @ TR
    ls = TS.T @ MS @ TS
    return [_sym(lr) << -EPS * np.eye(lr.shape[0]), _sym(ls) << -EPS * np.eye(ls.shape[0])]


def full_order_gamma(gp: GeneralizedPlant) -> float:
    """The full-order H-infinity optimum on ``gp`` (LMI, Gahinet-Apkarian)."""
    n = gp.n
    R = cp.Variable((n, n), symmetric=True)
    S = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    cons = _projected_lmis(gp, R, S, g) + [cp.bmat([[R, np.eye(n)], [np.eye(n), S]]) >> 0]
    if not _solve(cp.Problem(cp.Minimize(g), cons)):
        raise RuntimeError("full-order H-infinity LMI did not solve")
    return float(g.value)


class _CclProblem:
    """The CCL step at a fixed gamma, built once (DPP parameters: gamma and the linearization point)."""

    def __init__(self, gp: GeneralizedPlant):
        n = gp.n
        self.n = n
        self.R = cp.Variable((n, n), symmetric=True)
        self.S = cp.Variable((n, n), symmetric=True)
        self.g = cp.Parameter(nonneg=True)
        self.Rk = cp.Parameter((n, n), symmetric=True)
        self.Sk = cp.Parameter((n, n), symmetric=True)
        cons = _projected_lmis(gp, self.R, self.S, self.g)
        cons += [cp.bmat([[self.R, np.eye(n)], [np.eye(n), self.S]]) >> 0]
        # keep the variables bounded: trace(R S) can otherwise be matched by scaling
        cons += [self.R << 1e4 * np.eye(n), self.S << 1e4 * np.eye(n)]
        self.feasible = cp.Problem(cp.Minimize(cp.trace(self.R) + cp.trace(self.S)), cons)
        self.linear = cp.Problem(cp.Minimize(cp.trace(self.Rk @ self.S + self.Sk @ self.R)), cons)

    def run(self, gamma: float, iterations: int = 60, tol: float = 1e-4) -> tuple[np.ndarray | None, int]:
        """S with R = S^-1 (to tolerance) at ``gamma``, or None; and the iterations used."""
        self.g.value = gamma
        if not _solve(self.feasible):
            return None, 0
        R, S = self.R.value, self.S.value
        for it in range(1, iterations + 1):
            self.Rk.value, self.Sk.value = _sym(R), _sym(S)
            if not _solve(self.linear):
                return None, it
            R, S = self.R.value, self.S.value
            gap = float(np.trace(R @ S)) - self.n
            if gap < tol * self.n:
                return _sym(S), it
        return _sym(S), iterations


def gain_from_lyapunov(gp: GeneralizedPlant, P: np.ndarray) -> tuple[np.ndarray | None, float]:
    """Min gamma over K with the Lyapunov matrix P fixed (an LMI in K and gamma)."""
    m, p = gp.B2.shape[1], gp.C2.shape[0]
    K = cp.Variable((m, p))
    g = cp.Variable()
    A, B, C, D = (gp.A + gp.B2 @ K @ gp.C2, gp.B1 + gp.B2 @ K @ gp.D21, gp.C1 + gp.D12 @ K @ gp.C2,
                  gp.D11 + gp.D12 @ K @ gp.D21)
    M = _brl_blocks(A, B, C, D, P, g)
    if not _solve(cp.Problem(cp.Minimize(g), [_sym(M) << -EPS * np.eye(M.shape[0])])):
        return None, math.inf
    return K.value, float(g.value)


def lyapunov_from_gain(gp: GeneralizedPlant, K: np.ndarray) -> tuple[np.ndarray | None, float]:
    """Min gamma over P > 0 with K fixed (the bounded real lemma)."""
    n = gp.n
    P = cp.Variable((n, n), symmetric=True)
    g = cp.Variable()
    M = _brl_blocks(*gp.closed_loop(K), P, g)
    if not _solve(cp.Problem(cp.Minimize(g), [P >> EPS * np.eye(n), _sym(M) << -EPS * np.eye(M.shape[0])])):
        return None, math.inf
    return _sym(P.value), float(g.value)


def vk_iteration(gp: GeneralizedPlant, K: np.ndarray, iterations: int = 15,
                 tol: float = 1e-3) -> tuple[np.ndarray, float, int]:
    """Alternate P (K fixed) and K (P fixed), each minimizing gamma; returns the best (K, gamma)."""
    best_K, best_g = K, math.inf
    for it in range(1, iterations + 1):
        P, g_p = lyapunov_from_gain(gp, best_K)
        if P is None:
            break
        best_g = min(best_g, g_p)
        K_new, _ = gain_from_lyapunov(gp, P)
        if K_new is None:
            break
        _, g_new = lyapunov_from_gain(gp, K_new)
        if g_new < best_g * (1 - tol):
            best_K, best_g = K_new, g_new
        else:
            return best_K, best_g, it
    return best_K, best_g, iterations


def sof_hinf(gp: GeneralizedPlant, gamma_high: float = 100.0, bisection_steps: int = 8,
             gamma_full: float | None = None) -> SofDesign:
    """A static output-feedback H-infinity gain for ``gp``, solved from scratch.

    CCL at gammas rising from just above the full-order optimum (x 1.02, 1.1, 1.3, 2, 5, ...
    up to ``gamma_high``) until one gives a stabilizing gain, then bisection between the last
    gamma that failed and the best that worked; the V-K iteration polishes the result. The
    search rises instead of starting high: at a gamma far above the optimum the LMIs are
    badly scaled and can fail where a lower gamma succeeds. Raises RuntimeError if no
    stabilizing gain is found.
    """
    g_full = gamma_full if gamma_full is not None else full_order_gamma(gp)
    ccl = _CclProblem(gp)
    total = 0

    def attempt(gamma: float) -> tuple[np.ndarray, float] | None:
        nonlocal total
        S, it = ccl.run(gamma)
        total += it
        K = gain_from_lyapunov(gp, S)[0] if S is not None else None
        if K is None or not is_stable(gp.closed_loop(K)[0]):
            return None
        _, g_cert = lyapunov_from_gain(gp, K)
        return (K, g_cert) if math.isfinite(g_cert) else None

    best: tuple[np.ndarray, float] | None = None
    low = g_full
    for factor in (1.02, 1.1, 1.3, 2.0, 5.0, 20.0, 100.0):
        gamma = min(g_full * factor, gamma_high)
        best = attempt(gamma)
        if best is not None:
            high = min(gamma, best[1])
            break
        low = gamma
        if gamma >= gamma_high:
            break
    if best is None:
        raise RuntimeError(f"no stabilizing static output feedback found (gamma up to {gamma_high})")
    for _ in range(bisection_steps):
        if high / low < 1.01:
            break
        gamma = math.sqrt(low * high)
        found = attempt(gamma)
        if found is not None:
            if found[1] < best[1]:
                best = found
            high = min(gamma, found[1])
        else:
            low = gamma
    K, g, vk = vk_iteration(gp, best[0])
    return SofDesign(K, min(g, best[1]), g_full, total, vk)


# ---------------------------------------------------------------------- certificates
def is_stable(A: np.ndarray, margin: float = 1e-9) -> bool:
    """True when every eigenvalue of ``A`` has real part below ``-margin``."""
    return bool(np.max(np.linalg.eigvals(A).real) < -margin)


def hinf_norm_hamiltonian(A, B, C, D, tol: float = 1e-6) -> float:
    """H-infinity norm of a stable system by bisection on the Hamiltonian's imaginary eigenvalues."""
    if not is_stable(A):
        return math.inf
    # lower bound from a few frequencies
    freqs = np.concatenate([[0.0], np.logspace(-4, 4, 200)])
    low = max(sigma_max(A, B, C, D, w) for w in freqs)
    low = max(low, float(np.linalg.norm(D, 2)))
    high = 2 * low + 1e-12
    while _has_imaginary_eigenvalue(A, B, C, D, high):
        high *= 2
    while high - low > tol * max(1.0, low):
        mid = (low + high) / 2
        if _has_imaginary_eigenvalue(A, B, C, D, mid):
            low = mid
        else:
            high = mid
    return high


def _has_imaginary_eigenvalue(A, B, C, D, g) -> bool:
    R = g * g * np.eye(D.shape[1]) - D.T @ D
    if np.min(np.linalg.eigvalsh(R)) <= 0:
        return True
    Ri = np.linalg.inv(R)
    Ah = A + B @ Ri @ D.T @ C
    H = np.block([[Ah, g * B @ Ri @ B.T],
                  [-g * C.T @ (np.eye(C.shape[0]) + D @ Ri @ D.T) @ C, -Ah.T]])
    eig = np.linalg.eigvals(H)
    scale = max(1.0, float(np.max(np.abs(eig))))
    return bool(np.any(np.abs(eig.real) < 1e-8 * scale))


def sigma_max(A, B, C, D, w: float) -> float:
    """Largest singular value of C (jw I - A)^-1 B + D at ``w`` [rad/s]."""
    G = C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D
    return float(np.linalg.norm(G, 2))


def hinf_norm_sweep(A, B, C, D, points: int = 2000) -> float:
    """Largest singular value over a log-spaced frequency grid (a lower bound of the norm)."""
    freqs = np.concatenate([[0.0], np.logspace(-4, 3, points)])
    return max(sigma_max(A, B, C, D, w) for w in freqs)
