"""What every autopilot shares: measurements, setpoints, outputs, and the plant family (no rclpy).

An autopilot maps a measurement (an :class:`infante_core.samples.OdometrySample`, NED/FRD) and a
setpoint (depth, pitch, heading, yaw-rate feed-forward, speed) to fin and thrust commands.
Validation raises typed errors (:class:`MeasurementError`, :class:`SetpointError`), which the
node catches and counts; any other exception is a bug and is not disguised as bad input.
"""

from __future__ import annotations

import dataclasses
import math
from functools import lru_cache

import numpy as np
from infante_core.errors import InfanteError
from infante_core.frames import wrap_angle
from infante_core.ranges import DEPTH_M, SPEED_MPS
from infante_core.samples import ODOMETRY_FIELDS, OdometrySample

from infante_sim.linearize import IX, LinearModel, linearize_full
from infante_sim.params import InfanteParameters

#: Speeds the plant family is linearized at [m/s]; schedules pick the nearest (or interpolate).
SPEED_GRID_STEP = 0.05


@dataclasses.dataclass(slots=True)  # not frozen: a frozen dataclass's __init__ costs ~3 us per step
class Command:
    """Fin deflections [rad] and thrust [N], plus what the step reports."""

    bow: float
    stern: float
    rudder: float
    thrust: float
    mode: str = "tracking"
    solver_status: str = "n/a"
    solve_time_us: float = 0.0
    iterations: int = 0
    scheduled_speed: float = 0.0
    active_constraints: int = 0
    max_slack: float = 0.0
    fault_reason: str = ""


#: Physically plausible magnitudes of the measurement fields; beyond them a sample is malformed.
PLAUSIBLE = {"x": 1e7, "y": 1e7, "z": DEPTH_M.high, "phi": 4.0, "theta": 4.0, "psi": 7.0, "u": 20.0, "v": 20.0,
             "w": 20.0, "p": 20.0, "q": 20.0, "r": 20.0, "time": 1e9}


_PLAUSIBLE_ITEMS = tuple((name, PLAUSIBLE[name]) for name in ODOMETRY_FIELDS)


class MeasurementError(InfanteError, ValueError):
    """A measurement that an autopilot refuses; the message names the field and the value."""


class SetpointError(InfanteError, ValueError):
    """A setpoint that an autopilot refuses; the message names the field and the value."""


def validate_measurement(meas: OdometrySample) -> None:
    """Check every field of a measurement.

    Parameters
    ----------
    meas : OdometrySample
        NED/FRD navigation sample (``z`` may be the depth sensor's reading).

    Raises
    ------
    MeasurementError
        Naming the first missing, non-finite or implausible field.

    Examples
    --------
    >>> ok = OdometrySample(0.0, 0, 0, 10.0, 0, 0, 0, 2.0, 0, 0, 0, 0, 0)
    >>> validate_measurement(ok)
    >>> validate_measurement(ok.with_depth(float("nan")))
    Traceback (most recent call last):
    ...
    infante_control.common.autopilot.MeasurementError: measurement field 'z' must be a finite number, got nan
    """
    try:  # fast path: NaN and infinities fail the comparison, so one pass proves every field
        if all(-bound <= getattr(meas, name) <= bound for name, bound in _PLAUSIBLE_ITEMS):
            return
    except (AttributeError, TypeError):
        pass
    for name in ODOMETRY_FIELDS:
        value = getattr(meas, name, None)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise MeasurementError(f"measurement field '{name}' must be a finite number, got {value!r}")
        if abs(value) > PLAUSIBLE[name]:
            raise MeasurementError(f"measurement field '{name}' = {value!r} is beyond the plausible {PLAUSIBLE[name]}")


SETPOINT_BOUNDS = {"depth_m": tuple(DEPTH_M), "pitch_rad": (-1.0, 1.0), "heading_rad": (-7.0, 7.0),
                   "yaw_rate_ff_rad_s": (-1.0, 1.0), "surge_speed_mps": (0.0, 5.0)}


_SETPOINT_ITEMS = tuple(SETPOINT_BOUNDS.items())


def validate_setpoint(sp, depth_rating_m: float | None = None) -> None:
    """Check every field of a guidance setpoint (any object with the GuidanceSetpoint field names).

    Parameters
    ----------
    sp
        The setpoint.
    depth_rating_m : float, optional
        The vehicle's depth rating [m]; a deeper ``depth_m`` is refused.

    Raises
    ------
    SetpointError
        Naming the first non-finite or out-of-range field.
    """
    try:
        if all(low <= getattr(sp, name) <= high for name, (low, high) in _SETPOINT_ITEMS) and (
                depth_rating_m is None or sp.depth_m <= depth_rating_m):
            return
    except (AttributeError, TypeError):
        pass
    if depth_rating_m is not None and isinstance(getattr(sp, "depth_m", None), (int, float)) \
            and sp.depth_m > depth_rating_m:
        raise SetpointError(f"setpoint field 'depth_m' = {sp.depth_m!r} m is beyond the vehicle's depth rating "
                            f"{depth_rating_m:g} m")
    for name, (low, high) in SETPOINT_BOUNDS.items():
        value = getattr(sp, name, None)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise SetpointError(f"setpoint field '{name}' must be a finite number, got {value!r}")
        if not low <= value <= high:
            raise SetpointError(f"setpoint field '{name}' = {value!r} is outside [{low}, {high}]")


def direct_horizontal(setpoint, params: InfanteParameters) -> tuple[float, float] | None:
    """The rudder [rad] and thrust [N] a path follower commands itself, or None when the setpoint leaves them to us.

    A path follower that backsteps to the rudder and controls the surge
    (:mod:`infante_control.guidance.follower`) sets ``commands_rudder_and_thrust`` and sends its
    ``rudder_rad`` and ``thrust_n`` in the setpoint; an autopilot then keeps the bow and stern
    planes (the vertical plane) and flies these two as they are, instead of its heading and
    surge loops. Without the flag (the LOS laws; a message whose fields kept their zero
    defaults) they are the autopilot's. With it, a value that is not finite, a rudder beyond
    ``fin_limit`` or a thrust outside the thruster's range is refused (:class:`SetpointError`,
    naming the field and the value).
    """
    if getattr(setpoint, "commands_rudder_and_thrust", False) is not True:
        return None
    rudder = getattr(setpoint, "rudder_rad", math.nan)
    thrust = getattr(setpoint, "thrust_n", math.nan)
    for name, value, low, high, unit in (("rudder_rad", rudder, -params.fin_limit, params.fin_limit, "rad"),
                                         ("thrust_n", thrust, params.thrust_min, params.thrust_max, "N")):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise SetpointError(f"setpoint field '{name}' must be a finite number when "
                                f"commands_rudder_and_thrust is set, got {value!r}")
        if not low <= value <= high:
            raise SetpointError(f"setpoint field '{name}' = {value!r} {unit} is outside [{low:g}, {high:g}] {unit}")
    return float(rudder), float(thrust)


def clamp_command(command: Command, params: InfanteParameters) -> Command:
    """``command`` with every fin within +/- ``fin_limit`` [rad] and the thrust within its range [N].

    The last guard before a command leaves a controller node: whatever a core, a held input or
    a measured fin made of it, no published command lies beyond what the actuators can do.

    Examples
    --------
    >>> from infante_sim.params import load_parameters
    >>> p = load_parameters()
    >>> c = clamp_command(Command(-999_999.9, 0.1, 2.0, 1e9), p)
    >>> (c.bow, c.stern, c.rudder, c.thrust) == (-p.fin_limit, 0.1, p.fin_limit, p.thrust_max)
    True
    """
    lim = params.fin_limit

    def fin(v: float) -> float:
        return min(max(v, -lim), lim)

    thrust = min(max(command.thrust, params.thrust_min), params.thrust_max)
    bow, stern, rudder = fin(command.bow), fin(command.stern), fin(command.rudder)
    if (bow, stern, rudder, thrust) == (command.bow, command.stern, command.rudder, command.thrust):
        return command
    return dataclasses.replace(command, bow=bow, stern=stern, rudder=rudder, thrust=thrust)


def actuator_implausibility(sample, previous, params: InfanteParameters, tolerance_rad: float = 1e-6,
                            rate_slack: float = 1.05) -> str:
    """Why a measured actuator state cannot be the plant's ("" when it can).

    The actuator model saturates every fin at ``fin_limit`` [rad], moves it at most at
    ``fin_rate_limit`` [rad/s] and keeps the thrust within [``thrust_min``, ``thrust_max``] [N].
    A deflection beyond the limit, a thrust outside the range, or a fin that moved further since
    ``previous`` (the last accepted sample, an :class:`~infante_core.samples.ActuatorSample`) than
    the rate limit allows over the time between their stamps is not a measurement.

    Examples
    --------
    >>> from infante_core.samples import ActuatorSample
    >>> from infante_sim.params import load_parameters
    >>> p = load_parameters()
    >>> actuator_implausibility(ActuatorSample(1.0, 1e6, 0.0, 0.0, 100.0), None, p)[:36]
    'bow deflection 1e+06 rad is beyond t'
    >>> before = ActuatorSample(1.0, 0.0, 0.0, 0.0, 100.0)
    >>> actuator_implausibility(ActuatorSample(1.01, 0.3, 0.0, 0.0, 100.0), before, p)[:30]
    'bow moved 0.3 rad in 0.010 s ('
    >>> actuator_implausibility(ActuatorSample(1.01, 0.001, 0.0, 0.0, 100.0), before, p)
    ''
    """
    lim = params.fin_limit + tolerance_rad
    fins = (("bow", sample.bow), ("stern", sample.stern), ("rudder", sample.rudder))
    for name, value in fins:
        if abs(value) > lim:
            return f"{name} deflection {value:.6g} rad is beyond the fin limit {params.fin_limit:g} rad"
    if not params.thrust_min - 1e-6 <= sample.thrust <= params.thrust_max + 1e-6:
        return (f"thrust {sample.thrust:.6g} N is outside the thruster's range "
                f"[{params.thrust_min:g}, {params.thrust_max:g}] N")
    if previous is not None:
        dt = sample.time - previous.time
        if dt > 0:
            reach = params.fin_rate_limit * dt * rate_slack + tolerance_rad
            for (name, value), before in zip(fins, (previous.bow, previous.stern, previous.rudder)):
                if abs(value - before) > reach:
                    return (f"{name} moved {abs(value - before):.3g} rad in {dt:.3f} s (the fin rate limit "
                            f"{params.fin_rate_limit:g} rad/s allows {reach:.3g} rad)")
    return ""


class HeadingUnwrapper:
    """Keeps a continuous heading so that linear controllers never see a 2 pi jump."""

    def __init__(self):
        self.value: float | None = None

    def update(self, psi: float) -> float:
        """The continuous heading [rad] for a new measured yaw ``psi`` [rad]."""
        self.value = psi if self.value is None else self.value + wrap_angle(psi - self.value)
        return self.value

    def reference(self, psi_ref: float) -> float:
        """The reference nearest to the current continuous heading."""
        return self.value + wrap_angle(psi_ref - self.value)


@lru_cache(maxsize=4096)
def _shared_linearization(params: InfanteParameters, speed: float) -> LinearModel:
    """``linearize_full(params, speed)``, shared by every PlantFamily of the process, its arrays read-only.

    A campaign builds an autopilot per run on the same nominal plant: the trims and Jacobians of
    its grid speeds (a least-squares trim each, a few ms) are then computed once per process.
    """
    model = linearize_full(params, speed)
    for value in [*vars(model).values(), *vars(model.trim).values()]:
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return model


class PlantFamily:
    """Linearizations of the plant on a speed grid (computed once per speed, cached).

    ``vertical(u)`` gives A (4x4), B (4x2) on [w, q, z, theta] x [bow, stern];
    ``horizontal(u)`` A (3x3), B (3x1) on [v, r, psi] x [rudder]; ``trim(u)`` the trim point.
    """

    def __init__(self, params: InfanteParameters, speed_min: float = SPEED_MPS.low, speed_max: float = SPEED_MPS.high,
                 grid_step: float | None = SPEED_GRID_STEP):
        self.params = params
        self.speed_min, self.speed_max = speed_min, speed_max
        if grid_step is not None and not grid_step > 0:
            raise InfanteError(f"PlantFamily: grid_step must be positive or None, got {grid_step!r}")
        #: Step of the speed grid [m/s]; None: linearize at the speed asked (to 1e-6 m/s), as the
        #: design-time certificates do (a snapped plant would hide what happens between grid speeds).
        self.grid_step = grid_step
        self._full = lru_cache(maxsize=4096)(lambda speed: _shared_linearization(params, speed))

    def snap(self, speed: float) -> float:
        """The grid speed nearest to ``speed`` (clipped to the family's range; 1e-6 m/s without a grid)."""
        clipped = min(max(speed, self.speed_min), self.speed_max)
        if self.grid_step is None:
            return round(clipped, 6)
        return round(round(clipped / self.grid_step) * self.grid_step, 6)

    def full(self, speed: float) -> LinearModel:
        """The 12-state linearization at the grid speed nearest to ``speed`` [m/s]."""
        return self._full(self.snap(speed))

    def vertical(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """A (4x4), B (4x2) on [w, q, z, theta] x [bow, stern] at ``speed`` [m/s]."""
        lm = self.full(speed)
        rows = [IX["w"], IX["q"], IX["z"], IX["theta"]]
        return lm.A[np.ix_(rows, rows)], lm.B[np.ix_(rows, [0, 1])]

    def horizontal(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """A (3x3), B (3x1) on [v, r, psi] x [rudder] at ``speed`` [m/s]."""
        lm = self.full(speed)
        rows = [IX["v"], IX["r"], IX["psi"]]
        return lm.A[np.ix_(rows, rows)], lm.B[np.ix_(rows, [2])]

    def trim_fins(self, speed: float) -> tuple[float, float]:
        """Trim (bow, stern) deflections [rad] at ``speed``."""
        c = self.full(speed).trim.command
        return float(c[0]), float(c[1])
