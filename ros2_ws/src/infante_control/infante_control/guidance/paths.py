"""Paths guidance follows: a circle (and a helix on it), waypoint lines, a lawnmower survey (no rclpy).

Frames: positions in NED [m], headings in the compass convention (NED yaw: 0 = north, pi/2 =
east, clockwise positive) [rad]. The circle's geometry and the signed cross-track error are
described in :mod:`infante_control.guidance.core`.
"""

from __future__ import annotations

import dataclasses
import math

from infante_core.frames import wrap_angle

from infante_control.guidance.settings import GuidanceConfigError
from infante_control.guidance.settings import check as _check

#: Smallest circle radius accepted [m]. The plant's steady turn at full rudder (0.436 rad)
#: and 2 m/s has a radius of about 24 m (tests/test_guidance.py checks it stays below this).
MIN_CIRCLE_RADIUS_M = 30.0
PATHS = ("none", "circle", "helix", "waypoints", "lawnmower")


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


def same_geometry(a, b) -> bool:
    """Whether two paths (or None) are the same line on the water, whatever their lookahead."""
    if a is None or b is None or type(a) is not type(b):
        return a is b
    return dataclasses.replace(a, lookahead_m=1.0) == dataclasses.replace(b, lookahead_m=1.0)
