"""Guidance: paths followed by line-of-sight, and depth and speed profiles (no rclpy).

Paths: a circle; a helix (the circle while the depth changes a set amount per lap); waypoint
lines, each leg left when the vehicle comes within the circle of acceptance of its end (or
passes its end); a lawnmower survey (waypoint lines, built from a start, a leg length, a
spacing and a number of legs). Past the last waypoint the vehicle holds the last leg's line.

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
Delta)`` at most ``max_correction_rad``), and adapt only while the vehicle is within
``adapt_band_m`` of the path (conditional integration): in a turn onto a new leg the error is
large for a while, for reasons no constant angle explains, and what the state learnt there it
would have to unlearn on the straight (measured on the lawnmower: 17 m overshoots without).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from infante_core.errors import InfanteError
from infante_core.frames import wrap_angle
from infante_core.ranges import COMMANDED_SPEED_MPS

from infante_sim.params import load_parameters

#: Smallest circle radius accepted [m]. The plant's steady turn at full rudder (0.436 rad)
#: and 2 m/s has a radius of about 24 m (tests/test_guidance.py checks it stays below this).
MIN_CIRCLE_RADIUS_M = 30.0
#: Forward-speed envelope [m/s]: the controllers are designed from 1.0 to 2.5 m/s.
SPEED_ENVELOPE_MPS = tuple(COMMANDED_SPEED_MPS)
DEPTH_PROFILES = ("constant", "step", "pulse", "ramp", "steps")
GUIDANCE_LAWS = ("los", "ilos", "alos")
PATHS = ("none", "circle", "helix", "waypoints", "lawnmower")
#: Largest measured crab angle (heading to course) guidance compensates [rad]: beyond it the
#: reading is not a crab (the vehicle is barely moving or sliding sideways).
MAX_CRAB_RAD = 0.5
#: Below this forward speed over ground [m/s] atan2(v, u) is no crab angle: the filter holds.
MIN_CRAB_SPEED_MPS = 0.5
#: Largest rate of the filtered crab angle [rad/s] (a current turning with the vehicle on a 30 m
#: circle at 2.5 m/s changes the crab at most about 0.08 rad/s times the crab).
MAX_CRAB_RATE_RAD_S = 0.05


class CrabFilter:
    """The crab angle that guidance compensates: a tracking filter on the measured atan2(v, u).

    The raw crab carries the sway velocity's noise divided by the speed (0.01 m/s at 2 m/s is
    0.005 rad at every sample): fed straight into the heading setpoint, the heading loop flies
    it, and the gain-scheduled loop's derivative action turns it into rudder noise (0.08 m of
    cross-track RMS on the 100 m circle with the campaigns' noise; 0.575 m over the ``wide``
    campaign). The filter is the second-order tracker (level c and rate c')

        c' = c_rate + 2 w (z - c),   c_rate' = w^2 (z - c)

    of bandwidth w [rad/s], whose transfer function (2 w s + w^2) / (s + w)^2 is 1 at DC with
    zero steady error to a ramp: a crab that changes at a constant rate (a current as the
    vehicle turns) is followed without the lag a first-order low-pass would leave (tau times
    the rate); a sinusoidal crab of frequency W is followed to (W / w)^2. The noise's variance
    is cut by about 5 w Ts / 4 (Ts the guidance period). The state is bounded
    (``MAX_CRAB_RAD``, ``MAX_CRAB_RATE_RAD_S``), a reading that is not finite or is taken below
    ``MIN_CRAB_SPEED_MPS`` leaves it where it is, and ``bandwidth_rad_s`` = 0 passes the
    bounded reading through unfiltered (the law as it was).
    """

    def __init__(self, bandwidth_rad_s: float = 0.2):
        _check("crab_filter_bandwidth_rad_s", bandwidth_rad_s, 0.0, 10.0, "rad/s")
        self.bandwidth_rad_s = float(bandwidth_rad_s)
        self.reset()

    def reset(self) -> None:
        """Forget the state: the next reading starts the filter."""
        self.crab_rad: float | None = None
        self.rate_rad_s = 0.0

    def update(self, crab_rad: float, forward_speed_mps: float, dt_s: float) -> float | None:
        """The filtered crab [rad] after the reading ``crab_rad`` [rad] taken at ``forward_speed_mps`` [m/s].

        ``dt_s`` [s] is the time since the last reading. None until a usable reading has come.
        """
        usable = math.isfinite(crab_rad) and math.isfinite(forward_speed_mps) and forward_speed_mps >= \
            MIN_CRAB_SPEED_MPS
        if not usable:
            return self.crab_rad
        z = min(max(crab_rad, -MAX_CRAB_RAD), MAX_CRAB_RAD)
        if self.crab_rad is None or self.bandwidth_rad_s == 0.0:
            self.crab_rad = z
            return z
        w, dt = self.bandwidth_rad_s, min(max(dt_s, 0.0), 1.0)
        k = min(w * dt, 0.5)  # the Euler step stays stable and damped for w dt <= 0.5
        error = z - self.crab_rad
        crab = self.crab_rad + self.rate_rad_s * dt + 2.0 * k * error
        rate = self.rate_rad_s + k * k / dt * error if dt > 0 else self.rate_rad_s
        self.crab_rad = min(max(crab, -MAX_CRAB_RAD), MAX_CRAB_RAD)
        self.rate_rad_s = min(max(rate, -MAX_CRAB_RATE_RAD_S), MAX_CRAB_RATE_RAD_S)
        return self.crab_rad


class GuidanceConfigError(InfanteError, ValueError):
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


@dataclasses.dataclass(frozen=True)
class WaypointPath:
    """Straight legs between waypoints (north, east) [m], at constant depth; corners sharp or rounded.

    Sharp corners (``fillet_radius_m`` 0): a leg ends when the vehicle comes within
    ``acceptance_radius_m`` of its end waypoint or passes the end's normal (along-leg distance
    beyond the leg's length). Rounded corners: each corner is an arc of ``fillet_radius_m``
    tangent to both legs (a segment of its own, followed with the yaw-rate feed-forward U/R, as
    the circle), the legs shortened to meet it; a segment ends where the next begins. The last
    leg's line is held. The signed cross-track error is positive right of the segment facing
    along it, as on the circle.
    """

    waypoints: tuple[tuple[float, float], ...]
    acceptance_radius_m: float = 10.0
    lookahead_m: float = 20.0
    fillet_radius_m: float = 0.0

    def __post_init__(self) -> None:
        if len(self.waypoints) < 2:
            raise GuidanceConfigError(f"waypoints must hold at least two (north, east) points, "
                                      f"got {len(self.waypoints)}")
        for i, (n, e) in enumerate(self.waypoints):
            _check(f"waypoints[{i}] north", n, -1e6, 1e6, "m")
            _check(f"waypoints[{i}] east", e, -1e6, 1e6, "m")
            if i and math.dist((n, e), self.waypoints[i - 1]) < 1.0:
                raise GuidanceConfigError(f"waypoints[{i}] = {(n, e)} is within 1 m of the one before: a leg needs "
                                          "a direction")
        _check("acceptance_radius_m", self.acceptance_radius_m, 0.5, 1e4, "m")
        _check("lookahead_m", self.lookahead_m, 1.0, 1e4, "m")
        if self.fillet_radius_m:
            _check("fillet_radius_m", self.fillet_radius_m, MIN_CIRCLE_RADIUS_M / 2, 1e4, "m")
        object.__setattr__(self, "segments", self._segments())

    def _segments(self) -> tuple[tuple, ...]:
        """("line", n0, e0, n1, e1) and ("arc", centre_n, centre_e, radius, start_bearing, sweep, clockwise)."""
        w, radius = [tuple(map(float, p)) for p in self.waypoints], self.fillet_radius_m
        courses = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(w[:-1], w[1:])]
        if not radius:
            return tuple(("line", *a, *b) for a, b in zip(w[:-1], w[1:]))
        out, start = [], w[0]
        for k in range(1, len(w) - 1):
            turn = wrap_angle(courses[k] - courses[k - 1])
            if abs(turn) < 1e-6:
                continue
            if abs(turn) > math.pi - 1e-3:
                raise GuidanceConfigError(f"waypoints[{k}] reverses the path; a rounded corner needs a turn below pi")
            cut = radius * math.tan(abs(turn) / 2)
            a, b = courses[k - 1], courses[k]
            entry = (w[k][0] - cut * math.cos(a), w[k][1] - cut * math.sin(a))
            leaving = (w[k][0] + cut * math.cos(b), w[k][1] + cut * math.sin(b))
            if math.dist(start, w[k]) < cut - 1e-9 or math.dist(w[k], w[k + 1]) < cut - 1e-9:
                raise GuidanceConfigError(f"fillet_radius_m = {radius} m does not fit the corner at waypoints[{k}] "
                                          f"(its arc needs {cut:.1f} m of each leg)")
            clockwise = turn > 0  # compass: a positive turn is to the right, clockwise seen from above
            side = math.pi / 2 if clockwise else -math.pi / 2
            centre = (entry[0] + radius * math.cos(a + side), entry[1] + radius * math.sin(a + side))
            if math.dist(start, entry) > 1e-9:
                out.append(("line", *start, *entry))
            out.append(("arc", *centre, radius, math.atan2(entry[1] - centre[1], entry[0] - centre[0]), abs(turn),
                        clockwise))
            start = leaving
        out.append(("line", *start, *w[-1]))
        return tuple(out)

    @property
    def legs(self) -> int:
        """Number of segments (legs, and arcs when the corners are rounded)."""
        return len(self.segments)

    def leg_geometry(self, leg: int, north: float, east: float) -> tuple[float, float, float, float, float,
                                                                         tuple[float, float]]:
        """Where the vehicle is against segment ``leg``.

        Returns (course [rad], signed cross-track error [m], distance along the segment [m], its
        length [m], yaw-rate feed-forward per m/s of speed [rad/m, clockwise +], the foot of the
        vehicle on it (north, east) [m]).
        """
        seg = self.segments[leg]
        if seg[0] == "line":
            _, n0, e0, n1, e1 = seg
            course = math.atan2(e1 - e0, n1 - n0)
            dn, de = north - n0, east - e0
            along = dn * math.cos(course) + de * math.sin(course)
            cross = -dn * math.sin(course) + de * math.cos(course)
            foot = (n0 + along * math.cos(course), e0 + along * math.sin(course))
            return course, cross, along, math.hypot(n1 - n0, e1 - e0), 0.0, foot
        _, cn, ce, radius, bearing0, sweep, clockwise = seg
        sign = 1.0 if clockwise else -1.0
        bearing = math.atan2(east - ce, north - cn)
        distance = math.hypot(north - cn, east - ce)
        swept = wrap_angle(bearing - bearing0) * sign
        swept = swept + 2 * math.pi if swept < -math.pi / 2 else swept
        course = wrap_angle(bearing + sign * math.pi / 2)
        cross = sign * (radius - distance)
        foot = (cn + radius * math.cos(bearing), ce + radius * math.sin(bearing))
        return course, cross, swept * radius, sweep * radius, sign / radius, foot

    def leg_done(self, leg: int, north: float, east: float) -> bool:
        """True when the vehicle has finished segment ``leg`` (never for the last one)."""
        if leg >= self.legs - 1:
            return False
        _, _, along, length, _, _ = self.leg_geometry(leg, north, east)
        if along >= length:
            return True
        end = self.segments[leg][3:5]
        return not self.fillet_radius_m and math.dist((north, east), end) <= self.acceptance_radius_m

    def points(self, n: int = 0) -> list[tuple[float, float]]:
        """(north, east) along the segments, in the order flown (arcs every 5 degrees)."""
        out = [tuple(self.segments[0][1:3])] if self.segments[0][0] == "line" else []
        for seg in self.segments:
            if seg[0] == "line":
                out.append((seg[3], seg[4]))
                continue
            _, cn, ce, radius, bearing0, sweep, clockwise = seg
            steps = max(2, math.ceil(math.degrees(sweep) / 5))
            sign = 1.0 if clockwise else -1.0
            out += [(cn + radius * math.cos(bearing0 + sign * sweep * k / steps),
                     ce + radius * math.sin(bearing0 + sign * sweep * k / steps)) for k in range(steps + 1)]
        return out


def lawnmower_waypoints(start_north_m: float, start_east_m: float, heading_rad: float, leg_length_m: float,
                        spacing_m: float, legs: int, turn_right: bool = True) -> tuple[tuple[float, float], ...]:
    """A lawnmower survey's waypoints (north, east) [m].

    ``legs`` parallel legs of ``leg_length_m`` [m], the first from the start along ``heading_rad``
    [rad, compass], each next one ``spacing_m`` [m] to the right (or left) and flown back.

    >>> lawnmower_waypoints(0.0, 0.0, 0.0, 100.0, 40.0, 3)
    ((0.0, 0.0), (100.0, 0.0), (100.0, 40.0), (0.0, 40.0), (0.0, 80.0), (100.0, 80.0))
    """
    _check("lawnmower_leg_length_m", leg_length_m, 10.0, 1e5, "m")
    _check("lawnmower_spacing_m", spacing_m, 5.0, 1e5, "m")
    if isinstance(legs, bool) or not isinstance(legs, int) or not 1 <= legs <= 1000:
        raise GuidanceConfigError(f"lawnmower_legs = {legs!r} is outside [1, 1000]")
    ahead = (math.cos(heading_rad), math.sin(heading_rad))
    side = (-ahead[1], ahead[0]) if turn_right else (ahead[1], -ahead[0])
    points = []
    for k in range(legs):
        offset = k * spacing_m
        base = (start_north_m + offset * side[0], start_east_m + offset * side[1])
        tip = (base[0] + leg_length_m * ahead[0], base[1] + leg_length_m * ahead[1])
        points += [base, tip] if k % 2 == 0 else [tip, base]
    return tuple((round(n, 9) + 0.0, round(e, 9) + 0.0) for n, e in points)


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
    adapt_band_m : float
        The state adapts only while ``|e|`` is at most this [m].
    """

    def __init__(self, law: str = "alos", lookahead_m: float = 20.0, alos_gain: float = 0.05,
                 ilos_sigma: float = 0.2, max_correction_rad: float = 0.3, adapt_band_m: float = 5.0):
        if law not in GUIDANCE_LAWS:
            raise GuidanceConfigError(f"guidance_law = {law!r} is not one of {GUIDANCE_LAWS}")
        _check("lookahead_m", lookahead_m, 1.0, 1e4, "m")
        _check("alos_gain", alos_gain, 0.0, 10.0, "1/m")
        _check("ilos_sigma", ilos_sigma, 0.0, 10.0, "-")
        _check("los_max_correction_rad", max_correction_rad, 0.0, 1.0, "rad")
        _check("los_adapt_band_m", adapt_band_m, 0.0, 1e4, "m")
        self.adapt_band_m = adapt_band_m
        self.law, self.lookahead_m = law, lookahead_m
        self.alos_gain, self.ilos_sigma, self.max_correction_rad = alos_gain, ilos_sigma, max_correction_rad
        self.crab_rad = 0.0  # ALOS: beta_hat [rad]
        self.integral_m = 0.0  # ILOS: y_int [m]
        self.correction_rad = 0.0  # what the law adds to plain LOS, for the status [rad]

    def reset(self) -> None:
        """Forget the adapted state (beta_hat, y_int): on a new segment of a waypoint path."""
        self.crab_rad = self.integral_m = self.correction_rad = 0.0

    def heading(self, chi_p: float, e: float, speed_mps: float, dt_s: float) -> float:
        """The heading setpoint [rad] for path heading ``chi_p`` [rad] and cross-track error ``e`` [m]."""
        delta = self.lookahead_m
        if abs(e) > self.adapt_band_m:
            dt_s = 0.0  # conditional integration: far from the path the state holds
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
    los_target_north_m: float = math.nan  # the LOS aim point: lookahead ahead of the projection (NED) [m]
    los_target_east_m: float = math.nan
    path_leg: int = 0  # the waypoint leg being flown (0 on a circle)


class Guidance:
    """Produces setpoints from the vehicle's position and time.

    Parameters
    ----------
    depth : DepthProfile
    speed : SpeedProfile
    path : CirclePath, WaypointPath or None
        None holds ``heading_rad``.
    heading_rad : float
        Heading held when there is no path [rad, compass].
    los : LineOfSight, optional
        The path-following law; default ALOS with the path's lookahead.
    compensate_crab : bool
        Turn the law's course into a heading with the measured crab angle (see :meth:`update`).
    crab_filter : CrabFilter, optional
        How the measured crab is filtered before it is compensated (default bandwidth 0.2 rad/s).
    helix_depth_per_lap_m : float
        On a circle, a helix: the depth goes from the profile's ``depth_m`` towards its
        ``final_m`` by this much per lap of arc length [m] (0: the depth profile in time).
    turn_radius_m : float
        The tightest turn guidance asks for [m]: the heading setpoint turns at most
        ``U / turn_radius_m`` [rad/s], and while it is so limited the yaw-rate feed-forward is that
        rate (a turn onto a new leg is a ramp the heading loops track, not a step of up to pi
        they saturate on). 0 leaves the law's heading as it is.
    """

    def __init__(self, depth: DepthProfile, speed: SpeedProfile, path: CirclePath | WaypointPath | None = None,
                 heading_rad: float = 0.0, los: LineOfSight | None = None, compensate_crab: bool = True,
                 helix_depth_per_lap_m: float = 0.0, turn_radius_m: float = 0.0,
                 crab_filter: CrabFilter | None = None):
        _check("heading_rad", heading_rad, -2 * math.pi, 2 * math.pi, "rad")
        self.depth = depth
        self.speed = speed
        self.path = path
        self.heading = wrap_angle(heading_rad)
        self.los = los if los is not None else LineOfSight("alos", path.lookahead_m if path else 20.0)
        self.compensate_crab = bool(compensate_crab)
        self.crab_filter = crab_filter if crab_filter is not None else CrabFilter()
        _check("helix_depth_per_lap_m", helix_depth_per_lap_m, 0.0, 1e3, "m")
        if helix_depth_per_lap_m and not isinstance(path, CirclePath):
            raise GuidanceConfigError("helix_depth_per_lap_m needs a circle (path 'helix')")
        self.helix_depth_per_lap_m = float(helix_depth_per_lap_m)
        if turn_radius_m:
            _check("turn_radius_m", turn_radius_m, MIN_CIRCLE_RADIUS_M / 2, 1e4, "m")
        self.turn_radius_m = float(turn_radius_m)
        self._last_heading: float | None = None  # the last heading setpoint (rate-limited) [rad]
        self._last_bearing: float | None = None
        self._last_time: float | None = None
        self.along_track_m = 0.0
        self.leg = 0  # the waypoint leg being flown
        self._legs_done_m = 0.0  # the length of the legs finished [m]

    def carry_over(self, previous: Guidance) -> None:
        """Continue from ``previous``, the guidance this one replaces (new parameters).

        Its progress along the same path carries over, and its law's adapted state when the law
        is the same (a new law starts from zero).
        """
        if same_geometry(self.path, previous.path):
            self.along_track_m, self.leg = previous.along_track_m, previous.leg
            self._legs_done_m, self._last_bearing = previous._legs_done_m, previous._last_bearing
        if self.los.law == previous.los.law:
            self.los.crab_rad, self.los.integral_m = previous.los.crab_rad, previous.los.integral_m
        if self.crab_filter.bandwidth_rad_s == previous.crab_filter.bandwidth_rad_s:
            self.crab_filter.crab_rad = previous.crab_filter.crab_rad
            self.crab_filter.rate_rad_s = previous.crab_filter.rate_rad_s

    def path_points(self, t: float = 0.0, laps: int = 3) -> list[tuple[float, float, float]]:
        """The path as (north, east, depth) points [m, NED] for viewers.

        The circle at the depth of time ``t``, a helix over ``laps`` laps (or until it reaches its
        final depth), the waypoint segments.
        """
        if self.path is None:
            return []
        if isinstance(self.path, CirclePath) and self.helix_depth_per_lap_m:
            start, end = self.depth.depth_m, self.depth.final_m
            laps = min(laps, math.ceil(abs(end - start) / self.helix_depth_per_lap_m) + 1)
            ring = self.path.points()[:-1]
            out = []
            for k in range(laps * len(ring) + 1):
                lap = k / len(ring)
                north, east = ring[k % len(ring)]
                depth = start + math.copysign(min(lap * self.helix_depth_per_lap_m, abs(end - start)), end - start)
                out.append((north, east, depth))
            return out
        depth = self.depth(t)
        return [(north, east, depth) for north, east in self.path.points()]

    def helix_depth(self) -> float:
        """The helix's depth [m] after ``along_track_m`` of arc: from ``depth_m`` towards ``final_m``."""
        start, end = self.depth.depth_m, self.depth.final_m
        laps = abs(self.along_track_m) / (2 * math.pi * self.path.radius_m)
        return start + math.copysign(min(laps * self.helix_depth_per_lap_m, abs(end - start)), end - start)

    def update(self, t: float, north: float, east: float, crab_rad: float | None = None,
               forward_speed_mps: float | None = None) -> Setpoint:
        """Setpoint at time ``t`` [s] for a vehicle at (north, east) [m].

        ``crab_rad`` is the measured angle from heading to course over ground, atan2(v, u) of the
        body-frame ground velocity [rad], and ``forward_speed_mps`` its u [m/s] (None: taken as
        the commanded speed). Given, the law's course is turned into a heading with the crab
        filtered by :attr:`crab_filter` (sideslip and current compensated by measurement; ALOS
        then adapts only to what remains, such as the heading loop's lag); None steers the
        heading directly.
        """
        speed = self.speed(t)
        dt = 0.0 if self._last_time is None else min(max(t - self._last_time, 0.0), 1.0)
        self._last_time = t
        crab = None
        if self.compensate_crab and crab_rad is not None:
            crab = self.crab_filter.update(float(crab_rad), speed if forward_speed_mps is None
                                           else float(forward_speed_mps), dt)
        depth, kind = self.depth(t), self.depth.kind
        target = (math.nan, math.nan)
        if self.path is None:
            heading, e, ff = self.heading, 0.0, 0.0
        else:
            if isinstance(self.path, WaypointPath):
                while self.path.leg_done(self.leg, north, east):
                    self._legs_done_m += self.path.leg_geometry(self.leg, north, east)[3]
                    self.leg += 1
                    self.los.reset()  # a new segment's offset is its own (a leg's course, an arc's turn)
                chi_p, e, along, _, curvature, foot = self.path.leg_geometry(self.leg, north, east)
                self.along_track_m = self._legs_done_m + along
                ff = curvature * speed
            else:
                chi_p, e, bearing = self.path.geometry(north, east)
                if self._last_bearing is not None:
                    step = wrap_angle(bearing - self._last_bearing) * (1.0 if self.path.clockwise else -1.0)
                    self.along_track_m += step * self.path.radius_m
                self._last_bearing = bearing
                foot = (self.path.center_north_m + self.path.radius_m * math.cos(bearing),
                        self.path.center_east_m + self.path.radius_m * math.sin(bearing))
                ff = (1.0 if self.path.clockwise else -1.0) * speed / self.path.radius_m
                if self.helix_depth_per_lap_m:
                    depth, kind = self.helix_depth(), "helix"
            heading = self.los.heading(chi_p, e, speed, dt)
            if crab is not None:
                heading = wrap_angle(heading - crab)
            lookahead = self.los.lookahead_m
            target = (foot[0] + lookahead * math.cos(chi_p), foot[1] + lookahead * math.sin(chi_p))
            if self.turn_radius_m and self._last_heading is not None and dt > 0:
                most = speed / self.turn_radius_m * dt
                change = wrap_angle(heading - self._last_heading)
                if abs(change) > most:
                    heading = wrap_angle(self._last_heading + math.copysign(most, change))
                    ff = math.copysign(speed / self.turn_radius_m, change)
            self._last_heading = heading
        return Setpoint(time=t, depth_m=depth, pitch_rad=0.0, heading_rad=heading, yaw_rate_ff_rad_s=ff,
                        surge_speed_mps=speed, cross_track_error_m=e, along_track_m=self.along_track_m,
                        depth_profile=kind, los_target_north_m=target[0], los_target_east_m=target[1],
                        path_leg=self.leg)


def same_geometry(a, b) -> bool:
    """Whether two paths (or None) are the same line on the water, whatever their lookahead."""
    if a is None or b is None or type(a) is not type(b):
        return a is b
    return dataclasses.replace(a, lookahead_m=1.0) == dataclasses.replace(b, lookahead_m=1.0)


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
    "helix_depth_per_lap_m": 10.0,
    "waypoints": [0.0, 0.0, 200.0, 0.0],
    "acceptance_radius_m": 10.0,
    "fillet_radius_m": 0.0,
    "lawnmower_start_north_m": 0.0,
    "lawnmower_start_east_m": 0.0,
    "lawnmower_heading_rad": 0.0,
    "lawnmower_leg_length_m": 200.0,
    "lawnmower_spacing_m": 50.0,
    "lawnmower_legs": 4,
    "lawnmower_turn_right": True,
    "lookahead_m": 20.0,
    "turn_radius_m": 30.0,
    "guidance_law": "alos",
    "alos_gain": 0.05,
    "ilos_sigma": 0.2,
    "los_max_correction_rad": 0.3,
    "los_adapt_band_m": 5.0,
    "crab_compensation": True,
    "crab_filter_bandwidth_rad_s": 0.2,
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
    if values["path"] not in PATHS:
        raise GuidanceConfigError(f"path = {values['path']!r} is not one of {PATHS}")
    path = None
    if values["path"] == "helix":
        _check("depth_final_m", values["depth_final_m"], 0.0, values["depth_rating_m"], "m")
    if values["path"] in ("circle", "helix"):
        path = CirclePath(values["circle_center_north_m"], values["circle_center_east_m"], values["circle_radius_m"],
                          values["circle_clockwise"], values["lookahead_m"])
    elif values["path"] == "waypoints":
        flat = values["waypoints"]
        if len(flat) % 2:
            raise GuidanceConfigError(f"waypoints must be (north, east) pairs, got {len(flat)} numbers")
        path = WaypointPath(tuple((float(flat[i]), float(flat[i + 1])) for i in range(0, len(flat), 2)),
                            values["acceptance_radius_m"], values["lookahead_m"], values["fillet_radius_m"])
    elif values["path"] == "lawnmower":
        path = WaypointPath(lawnmower_waypoints(values["lawnmower_start_north_m"], values["lawnmower_start_east_m"],
                                                values["lawnmower_heading_rad"], values["lawnmower_leg_length_m"],
                                                values["lawnmower_spacing_m"], values["lawnmower_legs"],
                                                values["lawnmower_turn_right"]),
                            values["acceptance_radius_m"], values["lookahead_m"], values["fillet_radius_m"])
    los = LineOfSight(values["guidance_law"], values["lookahead_m"], values["alos_gain"], values["ilos_sigma"],
                      values["los_max_correction_rad"], values["los_adapt_band_m"])
    return Guidance(depth, speed, path, values["heading_rad"], los, values["crab_compensation"],
                    values["helix_depth_per_lap_m"] if values["path"] == "helix" else 0.0, values["turn_radius_m"],
                    CrabFilter(values["crab_filter_bandwidth_rad_s"]))
