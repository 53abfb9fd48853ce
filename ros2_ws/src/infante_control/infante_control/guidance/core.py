"""Guidance: a circular path followed by line-of-sight, and depth and speed profiles (no rclpy).

Frames: positions in NED [m], headings in the compass convention (NED yaw: 0 = north,
pi/2 = east, clockwise positive) [rad], depth positive down [m].

Circle geometry. With the bearing ``beta = atan2(e - e_c, n - n_c)`` of the vehicle seen
from the centre, a clockwise circle (seen from above) has path heading
``chi_p = beta + pi/2`` and a counter-clockwise one ``chi_p = beta - pi/2``. The signed
cross-track error ``e`` is positive when the vehicle is to the right of the path facing
along it: ``e = R - d`` clockwise, ``e = d - R`` counter-clockwise (``d`` the distance to
the centre). Line-of-sight with lookahead ``Delta`` (Fossen, 2011, ch. 10):
``chi_d = chi_p - atan(e / Delta)``, plus a yaw-rate feed-forward ``+-U/R``.

Plain LOS steers the *heading*; a sideslip (the hull's angle of attack in a turn, a cross
current) or a heading loop that lags a turning reference leaves a steady cross-track error of
about ``Delta tan(offset)`` (0.39 m of sideslip alone on the 100 m circle). Two laws remove it
(:class:`LineOfSight`):

* ALOS, adaptive LOS (Fossen, Pettersen & Galeazzi, IEEE TCST 23(2), 2015):
  ``chi_d = chi_p - beta_hat - atan(e / Delta)``,
  ``beta_hat' = gamma U e / sqrt(Delta^2 + e^2)``; beta_hat converges to the constant angle
  between heading and course (sideslip, crab, heading lag). The default.
* ILOS, integral LOS (Lekkas & Fossen, 2014): ``chi_d = chi_p - atan((e + sigma y_int) / Delta)``,
  ``y_int' = Delta e / ((e + sigma y_int)^2 + Delta^2)``.

Both states are bounded (anti-windup by projection: ``|beta_hat|`` and ``atan(sigma y_int /
Delta)`` at most ``max_correction_rad``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from infante_ros.frames import wrap_angle
from infante_ros.ranges import COMMANDED_SPEED_MPS
from infante_sim.params import load_parameters

#: Smallest circle radius accepted [m]. The plant's steady turn at full rudder (0.436 rad)
#: and 2 m/s has a radius of about 24 m (tests/test_guidance.py checks it stays below this).
MIN_CIRCLE_RADIUS_M = 30.0
#: Forward-speed envelope [m/s]: the controllers are designed from 1.0 to 2.5 m/s.
SPEED_ENVELOPE_MPS = tuple(COMMANDED_SPEED_MPS)
DEPTH_PROFILES = ("constant", "step", "pulse", "ramp", "steps")
GUIDANCE_LAWS = ("los", "ilos", "alos")
#: Largest measured crab angle (heading to course) guidance compensates [rad]: beyond it the
#: reading is not a crab (the vehicle is barely moving or sliding sideways).
MAX_CRAB_RAD = 0.5


class GuidanceConfigError(ValueError):
    """A guidance setting out of range; the message names the setting, its value and the bound."""


def _check(name: str, value: float, low: float, high: float, unit: str) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or not low <= value <= high:
        raise GuidanceConfigError(f"{name} = {value!r} {unit} is outside [{low}, {high}] {unit}")


@dataclasses.dataclass(frozen=True)
class CirclePath:
    """A horizontal circle at constant depth: centre (north, east) [m], radius [m]."""

    center_north_m: float = 0.0
    center_east_m: float = 0.0
    radius_m: float = 100.0
    clockwise: bool = True
    lookahead_m: float = 20.0

    def __post_init__(self) -> None:
        _check("circle_center_north_m", self.center_north_m, -1e6, 1e6, "m")
        _check("circle_center_east_m", self.center_east_m, -1e6, 1e6, "m")
        _check("circle_radius_m", self.radius_m, MIN_CIRCLE_RADIUS_M, 1e5, "m")
        _check("lookahead_m", self.lookahead_m, 1.0, 1e4, "m")

    def geometry(self, north: float, east: float) -> tuple[float, float, float]:
        """(path heading [rad], signed cross-track error [m], bearing from the centre [rad])."""
        dn, de = north - self.center_north_m, east - self.center_east_m
        distance = math.hypot(dn, de)
        bearing = math.atan2(de, dn)
        if self.clockwise:
            return wrap_angle(bearing + math.pi / 2), self.radius_m - distance, bearing
        return wrap_angle(bearing - math.pi / 2), distance - self.radius_m, bearing

    def los_heading(self, north: float, east: float) -> tuple[float, float]:
        """(LOS heading setpoint [rad], cross-track error [m])."""
        chi_p, e, _ = self.geometry(north, east)
        return wrap_angle(chi_p - math.atan2(e, self.lookahead_m)), e

    def points(self, n: int = 180) -> list[tuple[float, float]]:
        """(north, east) samples along the circle, in the direction of travel."""
        sign = 1.0 if self.clockwise else -1.0
        return [(self.center_north_m + self.radius_m * math.cos(sign * 2 * math.pi * k / n),
                 self.center_east_m + self.radius_m * math.sin(sign * 2 * math.pi * k / n)) for k in range(n + 1)]


class LineOfSight:
    """The heading law of path following and its state (see the module docstring).

    Parameters
    ----------
    law : str
        ``"los"``, ``"ilos"`` or ``"alos"``.
    lookahead_m : float
        Delta [m].
    alos_gain : float
        gamma [1/m]: the adaptation rate of beta_hat per metre of cross-track error and per m/s.
    ilos_sigma : float
        sigma [-]: the integral's weight in ILOS.
    max_correction_rad : float
        Bound on the correction (beta_hat, or atan(sigma y_int / Delta)) [rad].
    """

    def __init__(self, law: str = "alos", lookahead_m: float = 20.0, alos_gain: float = 0.05,
                 ilos_sigma: float = 0.2, max_correction_rad: float = 0.3):
        if law not in GUIDANCE_LAWS:
            raise GuidanceConfigError(f"guidance_law = {law!r} is not one of {GUIDANCE_LAWS}")
        _check("lookahead_m", lookahead_m, 1.0, 1e4, "m")
        _check("alos_gain", alos_gain, 0.0, 10.0, "1/m")
        _check("ilos_sigma", ilos_sigma, 0.0, 10.0, "-")
        _check("los_max_correction_rad", max_correction_rad, 0.0, 1.0, "rad")
        self.law, self.lookahead_m = law, lookahead_m
        self.alos_gain, self.ilos_sigma, self.max_correction_rad = alos_gain, ilos_sigma, max_correction_rad
        self.crab_rad = 0.0  # ALOS: beta_hat [rad]
        self.integral_m = 0.0  # ILOS: y_int [m]
        self.correction_rad = 0.0  # what the law adds to plain LOS, for the status [rad]

    def heading(self, chi_p: float, e: float, speed_mps: float, dt_s: float) -> float:
        """The heading setpoint [rad] for path heading ``chi_p`` [rad] and cross-track error ``e`` [m]."""
        delta = self.lookahead_m
        if self.law == "alos":
            rate = self.alos_gain * speed_mps * e / math.hypot(delta, e)
            lim = self.max_correction_rad
            self.crab_rad = min(max(self.crab_rad + rate * dt_s, -lim), lim)
            self.correction_rad = self.crab_rad
            return wrap_angle(chi_p - self.crab_rad - math.atan2(e, delta))
        if self.law == "ilos":
            sigma = self.ilos_sigma
            self.integral_m += dt_s * delta * e / ((e + sigma * self.integral_m) ** 2 + delta * delta)
            if sigma > 0:
                bound = delta * math.tan(self.max_correction_rad) / sigma
                self.integral_m = min(max(self.integral_m, -bound), bound)
            plain = math.atan2(e, delta)
            chi = math.atan2(e + sigma * self.integral_m, delta)
            self.correction_rad = chi - plain
            return wrap_angle(chi_p - chi)
        return wrap_angle(chi_p - math.atan2(e, delta))


@dataclasses.dataclass(frozen=True)
class DepthProfile:
    """Commanded depth against time [m, positive down; s].

    kinds: ``constant`` (``depth_m``); ``step`` (``depth_m`` then ``final_m`` from ``start_s``);
    ``pulse`` (the seed's: ``depth_m + amplitude_m`` during the first half of every
    ``period_s`` from ``start_s``); ``ramp`` (``depth_m`` to ``final_m`` from ``start_s`` at
    ``rate_mps``); ``steps`` (``steps``: (time, depth) pairs, held from each time on).
    """

    kind: str = "constant"
    depth_m: float = 10.0
    final_m: float = 10.0
    start_s: float = 10.0
    amplitude_m: float = 8.0
    period_s: float = 100.0
    rate_mps: float = 0.5
    steps: tuple[tuple[float, float], ...] = ()
    depth_rating_m: float = 500.0

    def __post_init__(self) -> None:
        if self.kind not in DEPTH_PROFILES:
            raise GuidanceConfigError(f"depth_profile = {self.kind!r} is not one of {DEPTH_PROFILES}")
        _check("depth_m", self.depth_m, 0.0, self.depth_rating_m, "m")
        _check("start_s", self.start_s, 0.0, 1e7, "s")
        if self.kind in ("step", "ramp"):
            _check("depth_final_m", self.final_m, 0.0, self.depth_rating_m, "m")
        if self.kind == "pulse":
            _check("depth_m + pulse_amplitude_m", self.depth_m + self.amplitude_m, 0.0, self.depth_rating_m, "m")
            _check("pulse_period_s", self.period_s, 1.0, 1e7, "s")
        if self.kind == "ramp":
            _check("depth_rate_mps", self.rate_mps, 1e-3, 5.0, "m/s")
        if self.kind == "steps":
            if not self.steps:
                raise GuidanceConfigError("depth_steps must hold at least one (time, depth) pair, got none")
            previous = -math.inf
            for i, (t, d) in enumerate(self.steps):
                _check(f"depth_steps[{i}] time", t, 0.0, 1e7, "s")
                _check(f"depth_steps[{i}] depth", d, 0.0, self.depth_rating_m, "m")
                if t <= previous:
                    raise GuidanceConfigError(
                        f"depth_steps times must increase; step {i} at {t} s follows {previous} s")
                previous = t

    def __call__(self, t: float) -> float:
        """The commanded value at sim time ``t`` [s] (depth [m] or speed [m/s])."""
        if self.kind == "constant" or t < self.start_s and self.kind != "steps":
            return self.depth_m
        if self.kind == "step":
            return self.final_m
        if self.kind == "pulse":
            return self.depth_m + (self.amplitude_m if (t - self.start_s) % self.period_s < self.period_s / 2 else 0.0)
        if self.kind == "ramp":
            travelled = self.rate_mps * (t - self.start_s)
            delta = self.final_m - self.depth_m
            return self.final_m if travelled >= abs(delta) else self.depth_m + math.copysign(travelled, delta)
        depth = self.depth_m
        for step_time, step_depth in self.steps:
            if t >= step_time:
                depth = step_depth
        return depth


@dataclasses.dataclass(frozen=True)
class SpeedProfile:
    """Commanded forward speed [m/s], constant or ramped.

    ``initial_mps``, ramped linearly to ``final_mps`` between ``ramp_start_s`` and
    ``ramp_end_s`` (equal values: constant).
    """

    initial_mps: float = 2.0
    final_mps: float = 2.0
    ramp_start_s: float = 0.0
    ramp_end_s: float = 0.0

    def __post_init__(self) -> None:
        low, high = SPEED_ENVELOPE_MPS
        _check("speed_mps", self.initial_mps, low, high, "m/s")
        _check("speed_final_mps", self.final_mps, low, high, "m/s")
        if self.ramp_end_s < self.ramp_start_s:
            raise GuidanceConfigError(
                f"speed_ramp_end_s = {self.ramp_end_s} s must not precede speed_ramp_start_s = {self.ramp_start_s} s")

    def __call__(self, t: float) -> float:
        """The commanded value at sim time ``t`` [s] (depth [m] or speed [m/s])."""
        if t <= self.ramp_start_s or self.ramp_end_s <= self.ramp_start_s:
            return self.initial_mps if t <= self.ramp_start_s else self.final_mps
        if t >= self.ramp_end_s:
            return self.final_mps
        fraction = (t - self.ramp_start_s) / (self.ramp_end_s - self.ramp_start_s)
        return self.initial_mps + fraction * (self.final_mps - self.initial_mps)


@dataclasses.dataclass(frozen=True)
class Setpoint:
    """What guidance asks of the autopilot at one instant (depth [m], angles [rad], speed [m/s])."""

    time: float
    depth_m: float
    pitch_rad: float
    heading_rad: float
    yaw_rate_ff_rad_s: float
    surge_speed_mps: float
    cross_track_error_m: float
    along_track_m: float
    depth_profile: str


class Guidance:
    """Produces setpoints from the vehicle's position and time.

    Parameters
    ----------
    depth : DepthProfile
    speed : SpeedProfile
    path : CirclePath or None
        None holds ``heading_rad``.
    heading_rad : float
        Heading held when there is no path [rad, compass].
    los : LineOfSight, optional
        The path-following law; default ALOS with the path's lookahead.
    compensate_crab : bool
        Turn the law's course into a heading with the measured crab angle (see :meth:`update`).
    """

    def __init__(self, depth: DepthProfile, speed: SpeedProfile, path: CirclePath | None = None,
                 heading_rad: float = 0.0, los: LineOfSight | None = None, compensate_crab: bool = True):
        _check("heading_rad", heading_rad, -2 * math.pi, 2 * math.pi, "rad")
        self.depth = depth
        self.speed = speed
        self.path = path
        self.heading = wrap_angle(heading_rad)
        self.los = los if los is not None else LineOfSight("alos", path.lookahead_m if path else 20.0)
        self.compensate_crab = bool(compensate_crab)
        self._last_bearing: float | None = None
        self._last_time: float | None = None
        self.along_track_m = 0.0

    def update(self, t: float, north: float, east: float, crab_rad: float | None = None) -> Setpoint:
        """Setpoint at time ``t`` [s] for a vehicle at (north, east) [m].

        ``crab_rad`` is the measured angle from heading to course over ground, atan2(v, u) of the
        body-frame ground velocity [rad]. Given, the law's course is turned into a heading with
        it (sideslip and current compensated by measurement; ALOS then adapts only to what
        remains, such as the heading loop's lag); None steers the heading directly.
        """
        speed = self.speed(t)
        dt = 0.0 if self._last_time is None else min(max(t - self._last_time, 0.0), 1.0)
        self._last_time = t
        if self.path is None:
            heading, e, ff = self.heading, 0.0, 0.0
        else:
            chi_p, e, bearing = self.path.geometry(north, east)
            heading = self.los.heading(chi_p, e, speed, dt)
            if self.compensate_crab and crab_rad is not None and math.isfinite(crab_rad):
                heading = wrap_angle(heading - min(max(crab_rad, -MAX_CRAB_RAD), MAX_CRAB_RAD))
            if self._last_bearing is not None:
                step = wrap_angle(bearing - self._last_bearing) * (1.0 if self.path.clockwise else -1.0)
                self.along_track_m += step * self.path.radius_m
            self._last_bearing = bearing
            ff = (1.0 if self.path.clockwise else -1.0) * speed / self.path.radius_m
        return Setpoint(time=t, depth_m=self.depth(t), pitch_rad=0.0, heading_rad=heading, yaw_rate_ff_rad_s=ff,
                        surge_speed_mps=speed, cross_track_error_m=e, along_track_m=self.along_track_m,
                        depth_profile=self.depth.kind)


def steps_from_flat(values: Sequence[float]) -> tuple[tuple[float, float], ...]:
    """[t0, d0, t1, d1, ...] -> ((t0, d0), (t1, d1), ...); an odd length is an error."""
    if len(values) % 2:
        raise GuidanceConfigError(f"depth_steps must be pairs of (time, depth), got {len(values)} numbers")
    return tuple((float(values[i]), float(values[i + 1])) for i in range(0, len(values), 2))


#: Every guidance setting with its default (the guidance node's parameters, a scenario's
#: ``guidance`` section). Units are in the names.
#: The depth rating of the vehicle the package describes [m]: the one place it is set is the plant's
#: parameter file; guidance, scenarios, controllers and the simulator all refuse depths beyond it.
VEHICLE_DEPTH_RATING_M = load_parameters().depth_rating

GUIDANCE_DEFAULTS = {
    "period_s": 0.1,
    "path": "circle",
    "heading_rad": 0.0,
    "circle_center_north_m": 0.0,
    "circle_center_east_m": 100.0,
    "circle_radius_m": 100.0,
    "circle_clockwise": True,
    "lookahead_m": 20.0,
    "guidance_law": "alos",
    "alos_gain": 0.05,
    "ilos_sigma": 0.2,
    "los_max_correction_rad": 0.3,
    "crab_compensation": True,
    "depth_profile": "constant",
    "depth_m": 10.0,
    "depth_final_m": 10.0,
    "depth_start_s": 10.0,
    "pulse_amplitude_m": 8.0,
    "pulse_period_s": 100.0,
    "depth_rate_mps": 0.5,
    "depth_steps": [0.0, 10.0],
    "depth_rating_m": VEHICLE_DEPTH_RATING_M,
    "speed_mps": 2.0,
    "speed_final_mps": 2.0,
    "speed_ramp_start_s": 0.0,
    "speed_ramp_end_s": 0.0,
}


def build_guidance(values: dict, vehicle_rating_m: float = VEHICLE_DEPTH_RATING_M) -> Guidance:
    """The guidance core from parameter values; raises GuidanceConfigError naming the value.

    ``depth_rating_m`` (the deepest depth guidance may ask) may not exceed the vehicle's own
    rating, ``vehicle_rating_m`` [m] (the plant parameters' ``depth_rating``).
    """
    if not values["depth_rating_m"] <= vehicle_rating_m:
        raise GuidanceConfigError(f"depth_rating_m = {values['depth_rating_m']!r} m exceeds the vehicle's depth "
                                  f"rating {vehicle_rating_m:g} m (infante_params.yaml: depth_rating)")
    depth = DepthProfile(kind=values["depth_profile"], depth_m=values["depth_m"], final_m=values["depth_final_m"],
                         start_s=values["depth_start_s"], amplitude_m=values["pulse_amplitude_m"],
                         period_s=values["pulse_period_s"], rate_mps=values["depth_rate_mps"],
                         steps=steps_from_flat(values["depth_steps"]) if values["depth_profile"] == "steps" else (),
                         depth_rating_m=values["depth_rating_m"])
    speed = SpeedProfile(values["speed_mps"], values["speed_final_mps"], values["speed_ramp_start_s"],
                         values["speed_ramp_end_s"])
    if values["path"] not in ("circle", "none"):
        raise GuidanceConfigError(f"path = {values['path']!r} is not 'circle' or 'none'")
    path = None
    if values["path"] == "circle":
        path = CirclePath(values["circle_center_north_m"], values["circle_center_east_m"], values["circle_radius_m"],
                          values["circle_clockwise"], values["lookahead_m"])
    los = LineOfSight(values["guidance_law"], values["lookahead_m"], values["alos_gain"], values["ilos_sigma"],
                      values["los_max_correction_rad"])
    return Guidance(depth, speed, path, values["heading_rad"], los, values["crab_compensation"])
