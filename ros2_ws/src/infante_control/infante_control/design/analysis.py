"""Linear analysis of the gain-scheduled loops: closed-loop poles, disk margins, sensitivities (no rclpy).

Design-time (python-control and its SLICOT routines for the multivariable disk margin). All
loops here are the *frozen-speed* linearizations: the plant linearized at a speed with the
fins' first-order servo lag, and the point controller flown there (the interpolated gain and
filter; the velocity form's linearization at an equilibrium is exactly this controller).

Conventions (those of MATLAB's ``diskmargin`` and python-control's ``disk_margins``): a loop
L is closed with negative feedback, S = (I + L)^-1, T = I - S. The balanced (skew 0) disk
margin alpha is 1 / mu(S - I/2): every simultaneous gain and phase change of the loops inside
the disk of radius alpha/2 around 1 (alpha = 0.5: gain in [0.6, 1.67], phase +/-28 deg) keeps
the loop stable. *Loop at a time* breaks one channel with the others closed (the diagonal of S);
*simultaneous* perturbs all channels at once (mu with a diagonal complex structure, an upper
bound from SLICOT AB13MD). At the plant input the channels are the fin commands; at the plant
output, the measurements.

Units: speeds [m/s], frequencies [rad/s], delays [s].
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np

from infante_control.common.autopilot import PlantFamily
from infante_control.common.lti import zoh_discretize
from infante_control.design.bank_design import LoopSpec, loop_model
from infante_control.scheduled.bank import interpolate_gain
from infante_control.scheduled.velocity_form import VelocityFormLoop, split_gain, velocity_matrices

#: Frequency grid for margins and peaks [rad/s].
OMEGA = np.logspace(-4, 2.5, 1500)


@dataclasses.dataclass(frozen=True)
class FrozenLoop:
    """Plant with fin lag (u_cmd -> y_meas) and controller (y_meas -> u_cmd) at one speed, continuous time."""

    speed: float
    plant: control.StateSpace
    controller: control.StateSpace


def frozen_loop(family: PlantFamily, spec: LoopSpec, points: list[dict], speed: float,
                lag_s: float | None = None, controller: bool = True) -> FrozenLoop:
    """The loop at ``speed`` [m/s] with the interpolated controller; ``lag_s`` the fin lag (default the spec's).

    ``controller=False`` leaves the controller out (None): the plant alone.
    """
    A, B = loop_model(family, spec, speed)
    n, m = B.shape
    lag = spec.fin_lag_s if lag_s is None else lag_s
    C = np.zeros((len(spec.measured), n))
    for i, state in enumerate(spec.measured):
        C[i, state] = 1.0
    if lag > 0:
        Ap = np.block([[A, B], [np.zeros((m, n)), -np.eye(m) / lag]])
        Bp = np.vstack([np.zeros((n, m)), np.eye(m) / lag])
        Cp = np.hstack([C, np.zeros((C.shape[0], m))])
    else:
        Ap, Bp, Cp = A, B, C
    plant = control.ss(Ap, Bp, Cp, np.zeros((Cp.shape[0], m)))
    return FrozenLoop(speed, plant, point_controller(spec, points, speed) if controller else None)


def point_controller(spec: LoopSpec, points: list[dict], speed: float) -> control.StateSpace:
    """The controller y_meas -> u_cmd at ``speed`` (the integrators take the measured tracked outputs)."""
    K = interpolate_gain(points, speed)
    wf = interpolate_gain(points, speed, "filter_rad_s")
    nm, ni, m = len(spec.measured), len(spec.integrated), len(spec.inputs)
    K_y, K_i, K_f = split_gain(K, nm, m, ni)
    select = np.zeros((ni, nm))  # e = select @ y: the integrated errors are measured outputs
    for i, state in enumerate(spec.integrated):
        select[i, spec.measured.index(state)] = 1.0
    Ac = np.block([[np.zeros((ni, ni)), np.zeros((ni, m))], [wf * K_i, -wf * np.eye(m) + wf * K_f]])
    Bc = np.vstack([select, wf * K_y])
    Cc = np.hstack([np.zeros((m, ni)), np.eye(m)])
    return control.ss(Ac, Bc, Cc, np.zeros((m, nm)))


def closed_loop_poles(loop: FrozenLoop) -> np.ndarray:
    """Continuous closed-loop poles (u = K(s) y, positive feedback as designed) [1/s]."""
    cl = control.feedback(loop.plant, loop.controller, sign=+1)
    return np.linalg.eigvals(cl.A)


def flown_controller_matrix(spec: LoopSpec, points: list[dict], speed: float, sample_time_s: float = 0.1,
                            grid_step: float = 0.01) -> np.ndarray:
    """The velocity form's discrete update [Ad | Bd] at ``speed`` as the node flies it.

    Built by :class:`~infante_control.scheduled.velocity_form.VelocityFormLoop` itself (its speed
    grid, its nearest-grid-point choice), so a certificate of this matrix is one of the code
    that runs. Rows: new [eta; u]; columns: [eta; u; y'; e].
    """
    key = (id(points), sample_time_s, grid_step)
    loop = _FLOWN_LOOPS.get(key)
    if loop is None or loop.points is not points:
        if len(_FLOWN_LOOPS) > 32:
            _FLOWN_LOOPS.clear()
        loop = VelocityFormLoop(points, len(spec.measured), len(spec.inputs), None, sample_time_s, 1.0, 1.0,
                                [1.0] * len(spec.integrated), grid_step=grid_step, n_int=len(spec.integrated))
        _FLOWN_LOOPS[key] = loop
    return loop.matrix(speed)


_FLOWN_LOOPS: dict = {}


def sampled_controller(spec: LoopSpec, points: list[dict], speed: float, sample_time_s: float = 0.1,
                       flown: bool = True) -> control.StateSpace:
    """K(z): the velocity form at ``speed`` from the measurements y(k) to the fin command u(k), at Ts.

    State [x_c(k-1); y(k-1)] with x_c = [eta; u] the velocity form's state::

        x_c(k) = Ad x_c(k-1) + Bdy (y(k) - y(k-1)) / Ts + Bde e(k),   u(k) = [0 I] x_c(k)

    (e the integrated errors, measured outputs in error coordinates). u(k) is held over
    [k, k+1) (lockstep: no computation delay). Positive feedback as designed (u = K y).
    ``flown``: the matrices of the node's own speed grid (nearest 0.01 m/s, see
    :func:`flown_controller_matrix`); otherwise the gain interpolated at ``speed`` exactly.
    The limits, the rate clip and the anti-windup are off (the linear loop about a trim).
    """
    nm, ni, m = len(spec.measured), len(spec.integrated), len(spec.inputs)
    if flown:
        M = flown_controller_matrix(spec, points, speed, sample_time_s)
        Ad, Bd = M[:, :2 * m], M[:, 2 * m:]
    else:
        K = interpolate_gain(points, speed)
        wf = interpolate_gain(points, speed, "filter_rad_s")
        Ad, Bd = zoh_discretize(*velocity_matrices(K, nm, m, wf, ni), sample_time_s)
    Bdy, Bde = Bd[:, :nm], Bd[:, nm:]
    select = np.zeros((ni, nm))
    for i, state in enumerate(spec.integrated):
        select[i, spec.measured.index(state)] = 1.0
    E = np.hstack([np.zeros((m, m)), np.eye(m)])
    nc = 2 * m
    into = Bdy / sample_time_s + Bde @ select  # x_c(k) per y(k)
    A = np.block([[Ad, -Bdy / sample_time_s], [np.zeros((nm, nc)), np.zeros((nm, nm))]])
    B = np.vstack([into, np.eye(nm)])
    C = E @ np.hstack([Ad, -Bdy / sample_time_s])
    D = E @ into
    return control.ss(A, B, C, D, sample_time_s)


def sampled_plant(family: PlantFamily, spec: LoopSpec, speed: float, sample_time_s: float = 0.1,
                  lag_s: float | None = None) -> control.StateSpace:
    """The plant with the fin lag, u_cmd(k) -> y_meas(k), under a zero-order hold at Ts."""
    plant = frozen_loop(family, spec, [], speed, lag_s, controller=False).plant
    Phi, Gam = zoh_discretize(plant.A, plant.B, sample_time_s)
    return control.ss(Phi, Gam, plant.C, plant.D, sample_time_s)


def sampled_loops(family: PlantFamily, spec: LoopSpec, points: list[dict], speed: float,
                  sample_time_s: float = 0.1, lag_s: float | None = None) -> dict[str, control.StateSpace]:
    """The sampled negative-feedback loops as flown, broken at the plant input and at the plant output."""
    P = sampled_plant(family, spec, speed, sample_time_s, lag_s)
    K = sampled_controller(spec, points, speed, sample_time_s)
    return {"input": -(K * P), "output": -(P * K)}


def sampled_margins(family: PlantFamily, spec: LoopSpec, points: list[dict], speed: float,
                    sample_time_s: float = 0.1, lag_s: float | None = None) -> dict:
    """:func:`loop_margins` of the sampled loop as flown (frequencies up to 0.99 of Nyquist)."""
    omega = OMEGA[OMEGA < 0.99 * math.pi / sample_time_s]
    return loop_margins(sampled_loops(family, spec, points, speed, sample_time_s, lag_s), omega)


def discrete_closed_loop(spec: LoopSpec, points: list[dict], family: PlantFamily, speed: float,
                         sample_time_s: float = 0.1, flown: bool = True) -> np.ndarray:
    """The sampled closed loop of the velocity form as flown: plant (with lag) under ZOH, controller at Ts.

    State [x_plant; x_controller(k-1); y(k-1)], the controller as :func:`sampled_controller`
    (the command computed from sample k is applied over [k, k+1)). Returns the closed-loop
    transition matrix.
    """
    P = sampled_plant(family, spec, speed, sample_time_s)
    K = sampled_controller(spec, points, speed, sample_time_s, flown)
    # x+ = Phi x + Gam u, u = C_K xi + D_K C x;  xi+ = A_K xi + B_K C x
    top = np.hstack([P.A + P.B @ K.D @ P.C, P.B @ K.C])
    bottom = np.hstack([K.B @ P.C, K.A])
    return np.vstack([top, bottom])


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue magnitude."""
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def _loops(loop: FrozenLoop) -> dict[str, control.StateSpace]:
    """Negative-feedback loop transfer functions broken at the plant input and at the plant output."""
    return {"input": -(loop.controller * loop.plant), "output": -(loop.plant * loop.controller)}


def _response(sys: control.StateSpace, omega: np.ndarray) -> np.ndarray:
    """Frequency response as an array (omega, outputs, inputs); continuous or sampled (omega below Nyquist)."""
    H = np.asarray(sys.frequency_response(omega).complex)
    if H.ndim == 1:
        H = H.reshape(1, 1, -1)
    return H.transpose(2, 0, 1)


def _sensitivities(L: control.StateSpace, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """L(jw), S = (I + L)^-1 and T = I - S over ``omega`` (arrays (omega, k, k))."""
    Ljw = _response(L, omega)
    eye = np.eye(L.ninputs)[None]
    S = np.linalg.inv(eye + Ljw)
    return Ljw, S, eye - S


def loop_margins(loops: dict[str, control.StateSpace], omega: np.ndarray) -> dict:
    """Disk margins (loop at a time and simultaneous), delay margins, peak ``|S|`` and ``|T|`` of each named loop.

    Continuous loops, or sampled ones with ``omega`` below their Nyquist frequency.
    """
    out = {}
    for where, L in loops.items():
        k = L.ninputs
        _, S, T = _sensitivities(L, omega)
        alpha_each = [float(1.0 / np.max(np.abs(S[:, i, i] - 0.5))) for i in range(k)]
        alpha_all = alpha_each[0] if k == 1 else simultaneous_disk_margin(S)
        delays = [delay_margin(1.0 / S[:, i, i] - 1.0, omega) for i in range(k)]
        out[where] = {"disk_margin_loop_at_a_time": alpha_each, "disk_margin_simultaneous": alpha_all,
                      "disk_gain_margin_db": float(20 * math.log10((1 + alpha_all / 2) / max(1 - alpha_all / 2, 1e-12)))
                      if alpha_all < 2 else math.inf,
                      "disk_phase_margin_deg": float(math.degrees(2 * math.atan(alpha_all / 2))),
                      "delay_margin_s": delays, "peak_S": float(np.max(np.linalg.norm(S, 2, axis=(1, 2)))),
                      "peak_T": float(np.max(np.linalg.norm(T, 2, axis=(1, 2))))}
    return out


def _balanced_norm(M: np.ndarray, sweeps: int = 4) -> np.ndarray:
    """sigma_max(D M D^-1) at each frequency of ``M`` (omega, k, k), D diagonal from Osborne's balancing.

    Any positive diagonal D gives an upper bound of mu with scalar complex blocks; Osborne's D (each
    row's off-diagonal norm equal to its column's) is close to the optimal one, at no SLICOT call.
    """
    k = M.shape[1]
    d = np.ones(M.shape[:2])
    mag = np.abs(M)
    for _ in range(sweeps):
        for i in range(k):
            scaled = mag * d[:, :, None] / d[:, None, :]
            row = np.sqrt(np.sum(scaled[:, i, :] ** 2, axis=1) - scaled[:, i, i] ** 2)
            col = np.sqrt(np.sum(scaled[:, :, i] ** 2, axis=1) - scaled[:, i, i] ** 2)
            ok = (row > 0) & (col > 0)
            d[ok, i] *= np.sqrt(col[ok] / row[ok])
    return np.linalg.norm(M * d[:, :, None] / d[:, None, :], 2, axis=(1, 2))


def simultaneous_disk_margin(S: np.ndarray) -> float:
    """Balanced (skew 0) simultaneous disk margin 1 / max_w mu(S(jw) - I/2) of sensitivities ``S`` (omega, k, k).

    The figure of python-control's ``disk_margins(L, omega, skew=0)`` (SLICOT AB13MD's upper bound of
    mu with k scalar complex blocks at each frequency), computed with fewer AB13MD calls: mu is never
    above the largest singular value (the scaling D = I), so the frequencies are visited in decreasing
    singular value and the search stops when no frequency left can raise the largest mu found. Over
    the 1500-frequency grid that is a few tens of calls instead of 1500 (0.6 ms each).
    """
    from slycot import ab13md

    k = S.shape[1]
    M = S - 0.5 * np.eye(k)[None]
    sigma = np.minimum(np.linalg.norm(M, 2, axis=(1, 2)), _balanced_norm(M))
    blocks, kinds = np.ones(k, dtype=int), np.full(k, 2, dtype=int)  # k scalar complex blocks
    worst_mu = 0.0
    for i in np.argsort(-sigma):
        if sigma[i] * (1.0 + 1e-9) <= worst_mu:
            break
        worst_mu = max(worst_mu, float(ab13md(np.ascontiguousarray(M[i]), blocks, kinds)[0]))
    return 1.0 / worst_mu if worst_mu > 0.0 else math.inf


def margins(loop: FrozenLoop, omega: np.ndarray = OMEGA) -> dict:
    """:func:`loop_margins` of the frozen loop at the plant input and output."""
    return loop_margins(_loops(loop), omega)


def delay_margin(Ljw: np.ndarray, omega: np.ndarray) -> float:
    """Smallest delay [s] that destabilizes a SISO loop with response ``Ljw`` (inf without crossover)."""
    mag = np.abs(Ljw)
    best = math.inf
    for i in np.nonzero((mag[:-1] - 1.0) * (mag[1:] - 1.0) <= 0)[0]:
        f = (1.0 - mag[i]) / (mag[i + 1] - mag[i]) if mag[i + 1] != mag[i] else 0.0
        w = omega[i] + f * (omega[i + 1] - omega[i])
        phase = np.angle(Ljw[i] + f * (Ljw[i + 1] - Ljw[i]))
        pm = (phase + math.pi) % (2 * math.pi)  # phase margin in [0, 2 pi)
        if w > 0:
            best = min(best, pm / w)
    return float(best)


def loop_curves(loops: dict[str, control.StateSpace], omega: np.ndarray) -> dict:
    """Largest singular values of S and T, and ``|L|`` and phase of each channel, for each named loop (plots)."""
    out = {}
    for where, L in loops.items():
        Ljw, S, T = _sensitivities(L, omega)
        diag = Ljw.diagonal(axis1=1, axis2=2)
        out[where] = {"S": np.linalg.norm(S, 2, axis=(1, 2)), "T": np.linalg.norm(T, 2, axis=(1, 2)),
                      "L_diag": np.abs(diag), "L_phase_deg": np.degrees(np.unwrap(np.angle(diag), axis=0))}
    return out


def sensitivity_curves(loop: FrozenLoop, omega: np.ndarray = OMEGA) -> dict:
    """:func:`loop_curves` of the frozen loop at the plant input and output."""
    return loop_curves(_loops(loop), omega)
