"""Trim and numerical linearization of the INFANTE model at any forward speed (no rclpy).

The reduced vertical-plane model has states ``[w, q, z, theta]`` (heave velocity [m/s],
pitch rate [rad/s], depth [m, positive down], pitch [rad]) and inputs
``[delta_b, delta_s]`` (bow and stern plane deflection [rad]); at 2.0 m/s it reproduces the
seed's A and B. The horizontal-plane model has states ``[v, r, psi]`` and input
``[delta_r]``. Inputs here are fin *positions* (the servo lag is left out, as in the seed).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from infante_core.errors import InputError
from scipy.optimize import least_squares

from infante_sim.model import IX, N_STATES, STATE_NAMES, InfanteModel
from infante_sim.params import InfanteParameters

VERTICAL_STATES = ("w", "q", "z", "theta")
VERTICAL_INPUTS = ("delta_b", "delta_s")
HORIZONTAL_STATES = ("v", "r", "psi")
HORIZONTAL_INPUTS = ("delta_r",)
FIN_INPUTS = (IX["delta_b"], IX["delta_s"], IX["delta_r"], IX["thrust"])


@dataclasses.dataclass(frozen=True)
class TrimPoint:
    """Steady level flight at a forward speed.

    Attributes
    ----------
    speed : float
        Forward speed u [m/s].
    state : numpy.ndarray, shape (16,)
        Full state (actuators at their trim positions; depth 0, heading 0).
    command : numpy.ndarray, shape (4,)
        The command that holds the trim: [delta_b, delta_s, delta_r, thrust].
    """

    speed: float
    state: np.ndarray
    command: np.ndarray


@dataclasses.dataclass(frozen=True)
class LinearModel:
    """A continuous-time linear model ``x_dot = A x + B u`` about a trim point.

    Attributes
    ----------
    A : numpy.ndarray, shape (n, n)
    B : numpy.ndarray, shape (n, m)
    states, inputs : tuple of str
        Names of the state and input components, in order.
    speed : float
        The forward speed of the trim point [m/s].
    trim : TrimPoint
    """

    A: np.ndarray
    B: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    speed: float
    trim: TrimPoint

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A [1/s]."""
        return np.linalg.eigvals(self.A)

    def as_dict(self) -> dict:
        """A JSON-ready document: speed, state and input names, A and B."""
        return {"speed": self.speed, "states": list(self.states), "inputs": list(self.inputs),
                "A": self.A.tolist(), "B": self.B.tolist()}


def trim(params: InfanteParameters, speed: float) -> TrimPoint:
    """Level flight at ``speed`` [m/s]: solves for heave velocity, pitch, stern plane and thrust.

    The bow plane and rudder are held at zero; with a neutrally buoyant vehicle the trim is
    ``w = theta = delta_s = 0`` and thrust balances drag. Raises ValueError if no trim
    within the fin limits exists (e.g. a very heavy vehicle at low speed).
    """
    if not np.isfinite(speed) or speed <= 0.0:
        raise InputError(f"trim speed must be a finite number > 0 m/s, got {speed!r}")
    model = InfanteModel(params)

    def build(z: np.ndarray) -> tuple[list[float], list[float]]:
        w, theta, ds, thrust = z
        # level flight: depth rate zero -> w = u tan(theta) (phi = 0)
        state = [0.0] * N_STATES
        state[IX["u"]] = speed
        state[IX["w"]] = w
        state[IX["theta"]] = theta
        state[IX["delta_s"]] = ds
        state[IX["thrust"]] = thrust
        return state, [0.0, ds, 0.0, thrust]

    def residual(z: np.ndarray) -> np.ndarray:
        state, command = build(z)
        d = model.derivatives(state, command)
        # scale so that all four residuals are of order 1 near a solution
        return np.array([d[IX["u"]], d[IX["w"]], d[IX["q"]], d[IX["z"]]])

    drag = -params.X_uu * speed * abs(speed)
    sol = least_squares(residual, x0=[0.0, 0.0, 0.0, drag], xtol=1e-14, ftol=1e-14, gtol=1e-14)
    if not sol.success or np.max(np.abs(sol.fun)) > 1e-8:
        raise InputError(f"no trim found at speed {speed} m/s (residual {np.max(np.abs(sol.fun)):.3g})")
    state, command = build(sol.x)
    if abs(command[1]) > params.fin_limit:
        raise InputError(f"trim at speed {speed} m/s needs stern plane {command[1]:.3f} rad, "
                         f"beyond the fin limit {params.fin_limit} rad")
    return TrimPoint(speed=float(speed), state=np.array(state), command=np.array(command))


def jacobians(model: InfanteModel, state: np.ndarray, command: np.ndarray,
              step: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobians of the rigid-body dynamics about (state, command).

    Returns ``A`` of shape (12, 12) (eta and nu) and ``B`` of shape (12, 4), whose inputs
    are the *actual* actuator positions [delta_b, delta_s, delta_r, thrust] (the servo lag
    is left out, as in the seed's linear model).
    """
    state = np.asarray(state, dtype=float)

    def rigid(x12: np.ndarray, act: np.ndarray) -> np.ndarray:
        full = np.concatenate([x12, act])
        return np.array(model.derivatives(full, act)[:12])

    x0 = state[:12]
    a0 = state[[*FIN_INPUTS]].copy()
    a0[:] = command if command is not None else a0
    A = np.zeros((12, 12))
    B = np.zeros((12, 4))
    for j in range(12):
        dx = np.zeros(12)
        dx[j] = step
        A[:, j] = (rigid(x0 + dx, a0) - rigid(x0 - dx, a0)) / (2 * step)
    for j in range(4):
        da = np.zeros(4)
        da[j] = step * (1e3 if j == 3 else 1.0)
        B[:, j] = (rigid(x0, a0 + da) - rigid(x0, a0 - da)) / (2 * da[j])
    return A, B


def linearize_full(params: InfanteParameters, speed: float) -> LinearModel:
    """12-state linearization (eta, nu) with inputs [delta_b, delta_s, delta_r, thrust]."""
    point = trim(params, speed)
    A, B = jacobians(InfanteModel(params), point.state, point.command)
    return LinearModel(A=A, B=B, states=STATE_NAMES[:12], inputs=("delta_b", "delta_s", "delta_r", "thrust"),
                       speed=float(speed), trim=point)


def vertical_plane(params: InfanteParameters, speed: float) -> LinearModel:
    """The vertical-plane linear model at a forward speed (the seed's A, B at 2 m/s).

    Parameters
    ----------
    params : InfanteParameters
        The plant's coefficients (SI units).
    speed : float
        Forward speed through the water of the trim [m/s].

    Returns
    -------
    LinearModel
        ``A`` shape (4, 4) and ``B`` shape (4, 2) on states [w, q, z, theta] (m/s, rad/s, m,
        rad; deviations from trim) and inputs [delta_b, delta_s] (rad).

    Examples
    --------
    >>> from infante_sim.params import load_parameters
    >>> lm = vertical_plane(load_parameters(), 2.0)
    >>> lm.A.shape, lm.B.shape
    ((4, 4), (4, 2))
    >>> round(float(lm.A[0, 0]), 3), round(float(lm.A[2, 3]), 3), round(float(lm.B[1, 0]), 3)
    (-1.4, -2.0, 1.588)
    """
    full = linearize_full(params, speed)
    rows = [IX[name] for name in VERTICAL_STATES]
    cols = [0, 1]
    return LinearModel(A=full.A[np.ix_(rows, rows)], B=full.B[np.ix_(rows, cols)],
                       states=VERTICAL_STATES, inputs=VERTICAL_INPUTS, speed=float(speed), trim=full.trim)


def horizontal_plane(params: InfanteParameters, speed: float) -> LinearModel:
    """Reduced model: states [v, r, psi], input [delta_r], at ``speed`` [m/s]."""
    full = linearize_full(params, speed)
    rows = [IX[name] for name in HORIZONTAL_STATES]
    return LinearModel(A=full.A[np.ix_(rows, rows)], B=full.B[np.ix_(rows, [2])],
                       states=HORIZONTAL_STATES, inputs=HORIZONTAL_INPUTS, speed=float(speed), trim=full.trim)


def trimmed_state(params: InfanteParameters, speed: float, depth: float = 0.0, heading: float = 0.0) -> list[float]:
    """A 16-element state in steady level flight.

    Parameters
    ----------
    params : InfanteParameters
    speed : float
        Forward speed through the water [m/s].
    depth : float
        Depth of the CG [m], positive down.
    heading : float
        NED yaw [rad].

    Returns
    -------
    list of float, length 16
        The trim of :func:`trim` (pitch, heave velocity, stern plane, thrust) placed at
        ``depth`` and ``heading``.
    """
    state = list(trim(params, speed).state)
    state[IX["z"]] = depth
    state[IX["psi"]] = heading
    return state
