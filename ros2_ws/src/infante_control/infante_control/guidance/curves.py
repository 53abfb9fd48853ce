"""Paths parametrized by arc length, for a virtual target that moves along them (no rclpy).

A path follower with a virtual target (:mod:`infante_control.guidance.follower`) needs, at the
target's path parameter ``s`` [m of arc from the path's start], the point, the tangent's
direction and the signed curvature; the LOS laws of :mod:`.paths` ask only where the vehicle is
against a segment. :func:`curve_of` turns a :class:`~.paths.CirclePath` or a
:class:`~.paths.WaypointPath` (with rounded corners: a follower needs a tangent that does not
jump) into a :class:`Curve`.

Frames: NED positions [m], compass tangent angles (0 = north, clockwise positive) [rad],
curvature positive when the path turns right (clockwise seen from above) [1/m]. Beyond its ends a
waypoint path goes on as straight lines along its first and last tangents, so that the target,
and the Lyapunov argument, never meet an edge; a circle has none.
"""

from __future__ import annotations

import bisect
import dataclasses
import math

from infante_core.frames import wrap_angle

from infante_control.guidance.paths import CirclePath, WaypointPath
from infante_control.guidance.settings import GuidanceConfigError


@dataclasses.dataclass(frozen=True)
class PathPoint:
    """The path at one parameter: point (north, east) [m], tangent [rad, compass], curvature [1/m], segment."""

    north_m: float
    east_m: float
    tangent_rad: float
    curvature_per_m: float
    segment: int


class Curve:
    """A path parametrized by arc length ``s`` [m] (see the module docstring)."""

    #: The length of one lap of a closed path [m]; None for an open one.
    lap_m: float | None = None

    def at(self, s: float) -> PathPoint:
        """The path at parameter ``s`` [m]."""
        raise NotImplementedError

    def start_parameter(self, north: float, east: float) -> float:
        """Where a target starts for a vehicle at (north, east) [m]: its projection on the path [m]."""
        raise NotImplementedError


class CircleCurve(Curve):
    """A circle; ``s`` = 0 at the bearing ``start_bearing_rad`` from the centre, growing in the direction of travel."""

    def __init__(self, path: CirclePath, start_bearing_rad: float = 0.0):
        self.path, self.start_bearing_rad = path, float(start_bearing_rad)
        self.sign = 1.0 if path.clockwise else -1.0
        self.lap_m = 2 * math.pi * path.radius_m

    def at(self, s: float) -> PathPoint:
        """The circle at arc length ``s`` [m] from the start bearing, in the direction of travel."""
        p = self.path
        bearing = self.start_bearing_rad + self.sign * s / p.radius_m
        return PathPoint(p.center_north_m + p.radius_m * math.cos(bearing),
                         p.center_east_m + p.radius_m * math.sin(bearing),
                         wrap_angle(bearing + self.sign * math.pi / 2), self.sign / p.radius_m, 0)

    def start_parameter(self, north: float, east: float) -> float:
        """0: this curve's ``s`` starts at the bearing it was made with (:func:`curve_of` takes the vehicle's)."""
        return 0.0


class SegmentCurve(Curve):
    """The segments of a waypoint path with rounded corners, end to end, and a straight line beyond each end."""

    def __init__(self, path: WaypointPath):
        self.path = path
        self.segments = path.segments
        starts, total = [], 0.0
        for seg in self.segments:
            starts.append(total)
            total += _segment_length(seg)
        self.starts, self.length_m = tuple(starts), total
        for k, (a, b) in enumerate(zip(self.segments[:-1], self.segments[1:])):
            end, begin = _segment_at(a, _segment_length(a)), _segment_at(b, 0.0)
            if math.dist(end[:2], begin[:2]) > 1e-6 or abs(wrap_angle(end[2] - begin[2])) > 1e-6:
                raise GuidanceConfigError(f"waypoints: the path's tangent jumps between its segments {k} and {k + 1}; "
                                          "a path follower with a virtual target needs rounded corners "
                                          "(fillet_radius_m > 0)")

    def at(self, s: float) -> PathPoint:
        """The path at ``s`` [m]; before 0 and past the end, the straight lines of the end tangents."""
        if s <= 0.0:
            n, e, tangent, _ = _segment_at(self.segments[0], 0.0)
            return PathPoint(n + s * math.cos(tangent), e + s * math.sin(tangent), tangent, 0.0, 0)
        if s >= self.length_m:
            last = len(self.segments) - 1
            n, e, tangent, _ = _segment_at(self.segments[last], _segment_length(self.segments[last]))
            beyond = s - self.length_m
            return PathPoint(n + beyond * math.cos(tangent), e + beyond * math.sin(tangent), tangent, 0.0, last)
        k = bisect.bisect_right(self.starts, s) - 1
        n, e, tangent, curvature = _segment_at(self.segments[k], s - self.starts[k])
        return PathPoint(n, e, tangent, curvature, k)

    def start_parameter(self, north: float, east: float) -> float:
        """The vehicle's projection on the first segment's line [m], before the path's start when it is behind it.

        A vehicle behind the start has its target on the straight extension behind it (s < 0),
        so that its progress (a fleet's coordination parameter) says how far behind it is.
        """
        n0, e0, tangent, _ = _segment_at(self.segments[0], 0.0)
        along = (north - n0) * math.cos(tangent) + (east - e0) * math.sin(tangent)
        return min(along, _segment_length(self.segments[0]))


def _segment_length(seg: tuple) -> float:
    if seg[0] == "line":
        return math.hypot(seg[3] - seg[1], seg[4] - seg[2])
    return seg[3] * seg[5]  # radius * sweep


def _segment_at(seg: tuple, s: float) -> tuple[float, float, float, float]:
    """(north, east, tangent, curvature) at ``s`` [m] into a segment."""
    if seg[0] == "line":
        _, n0, e0, n1, e1 = seg
        tangent = math.atan2(e1 - e0, n1 - n0)
        return n0 + s * math.cos(tangent), e0 + s * math.sin(tangent), tangent, 0.0
    _, cn, ce, radius, bearing0, _, clockwise = seg
    sign = 1.0 if clockwise else -1.0
    bearing = bearing0 + sign * s / radius
    return (cn + radius * math.cos(bearing), ce + radius * math.sin(bearing), wrap_angle(bearing + sign * math.pi / 2),
            sign / radius)


def curve_of(path: CirclePath | WaypointPath, north: float, east: float) -> Curve:
    """The arc-length curve of ``path``; a circle's ``s`` = 0 is where the vehicle at (north, east) [m] projects."""
    if isinstance(path, CirclePath):
        return CircleCurve(path, math.atan2(east - path.center_east_m, north - path.center_north_m))
    if isinstance(path, WaypointPath):
        return SegmentCurve(path)
    raise GuidanceConfigError(f"a path follower needs a circle or a waypoint path, got {path!r}")
