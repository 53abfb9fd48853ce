"""Guidance: paths followed by line-of-sight or by the seed's Lyapunov follower, depth and speed profiles (no rclpy).

With ``guidance_law`` 'lyapunov' the path is followed by :class:`~.follower.PathFollower` (a
virtual target, backstepping to the rudder, surge control, adaptation: see
:mod:`infante_control.guidance.follower`); the setpoint then carries the rudder and the thrust
(``rudder_rad``, ``thrust_n``), which the autopilots fly as they are, keeping the planes.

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

from infante_core.frames import wrap_angle

from infante_control.guidance.curves import curve_of
from infante_control.guidance.follower import FollowerGains, HorizontalModel, PathFollower
from infante_control.guidance.laws import (  # noqa: F401  (re-exported: the one import users need)
    GUIDANCE_LAWS,
    LOS_LAWS,
    MAX_CRAB_RAD,
    MAX_CRAB_RATE_RAD_S,
    MIN_CRAB_SPEED_MPS,
    CrabFilter,
    LineOfSight,
)
from infante_control.guidance.paths import (  # noqa: F401
    MIN_CIRCLE_RADIUS_M,
    PATHS,
    CirclePath,
    WaypointPath,
    lawnmower_waypoints,
    same_geometry,
)
from infante_control.guidance.profiles import (  # noqa: F401
    DEPTH_PROFILES,
    SPEED_ENVELOPE_MPS,
    DepthProfile,
    SpeedProfile,
    steps_from_flat,
)
from infante_control.guidance.settings import FIELDS, GuidanceConfigError, GuidanceSettings  # noqa: F401
from infante_control.guidance.settings import check as _check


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
    commands_rudder_and_thrust: bool = False  # True: the autopilot flies rudder_rad and thrust_n as they are
    rudder_rad: float = math.nan  # the path follower's rudder [rad] (NaN with a LOS law: the heading loop steers)
    thrust_n: float = math.nan  # the path follower's thrust [N] (NaN with a LOS law: the autopilot's surge loop)
    target_s_m: float = math.nan  # the virtual target's path parameter (arc length) [m]
    target_speed_mps: float = math.nan  # its speed along the path s' [m/s]
    along_track_error_m: float = math.nan  # s1: the vehicle ahead (+) of the virtual target, along its tangent [m]
    target_cross_track_m: float = math.nan  # y1: the vehicle right (+) of the virtual target's tangent [m]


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
    follower : tuple of (FollowerGains, HorizontalModel), optional
        The Lyapunov path follower instead of ``los`` (guidance_law 'lyapunov'): its gains and
        what it is told of the plant. It needs the measurement at every update.
    period_s : float
        The follower's sample period [s] (the guidance period).
    """

    def __init__(self, depth: DepthProfile, speed: SpeedProfile, path: CirclePath | WaypointPath | None = None,
                 heading_rad: float = 0.0, los: LineOfSight | None = None, compensate_crab: bool = True,
                 helix_depth_per_lap_m: float = 0.0, turn_radius_m: float = 0.0,
                 crab_filter: CrabFilter | None = None,
                 follower: tuple[FollowerGains, HorizontalModel] | None = None, period_s: float = 0.1):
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
        self.follower_setup = follower
        if follower is not None and path is not None:
            curve_of(path, 0.0, 0.0)  # a path the follower cannot fly (sharp corners) is refused here, not in flight
        self.period_s = float(period_s)
        self.follower: PathFollower | None = None  # made at the first update (the circle's s = 0 is the start)
        #: The speed asked instead of the profile's [m/s] (a fleet's coordination sets it); None: the profile.
        self.speed_override_mps: float | None = None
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
        if self.follower_setup is not None and previous.follower is not None and same_geometry(
                self.path, previous.path) and self.follower_setup == previous.follower_setup:
            self.follower = previous.follower  # same path, same gains: the target and the estimates go on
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

    @property
    def law(self) -> str:
        """The path-following law flown: 'lyapunov' or the LOS law's name."""
        return "lyapunov" if self.follower_setup is not None else self.los.law

    def update(self, t: float, north: float, east: float, crab_rad: float | None = None,
               forward_speed_mps: float | None = None, measurement=None) -> Setpoint:
        """Setpoint at time ``t`` [s] for a vehicle at (north, east) [m].

        ``crab_rad`` is the measured angle from heading to course over ground, atan2(v, u) of the
        body-frame ground velocity [rad], and ``forward_speed_mps`` its u [m/s] (None: taken as
        the commanded speed). Given, the law's course is turned into a heading with the crab
        filtered by :attr:`crab_filter` (sideslip and current compensated by measurement; ALOS
        then adapts only to what remains, such as the heading loop's lag); None steers the
        heading directly. ``measurement``, the navigation sample (an
        :class:`infante_core.samples.OdometrySample`, NED/FRD), is what the Lyapunov follower
        flies on (its velocities, yaw rate and water speed); the LOS laws need only the position.
        """
        if self.follower_setup is not None and self.path is not None:
            if measurement is None:
                raise GuidanceConfigError("guidance_law 'lyapunov' needs the vehicle's measurement at every update")
            return self._follow(t, measurement)
        speed = self.speed(t) if self.speed_override_mps is None else self.speed_override_mps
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


    def _follow(self, t: float, meas) -> Setpoint:
        """The Lyapunov follower's setpoint: its rudder and thrust, heading and yaw-rate references, the target."""
        if self.speed_override_mps is None:
            speed = self.speed(t)
            h = 0.05  # the speed profile's rate by a central difference [m/s^2] (it is piecewise linear)
            speed_rate = (self.speed(t + h) - self.speed(max(t - h, 0.0))) / (t + h - max(t - h, 0.0))
        else:
            speed, speed_rate = self.speed_override_mps, 0.0
        if self.follower is None:
            gains, model = self.follower_setup
            curve = curve_of(self.path, meas.x, meas.y)
            self.follower = PathFollower(curve, model, gains, self.period_s, self.turn_radius_m or 30.0,
                                         curve.start_parameter(meas.x, meas.y))
            self._target_start_m = self.follower.s_m
        out = self.follower.step(t, meas, speed, speed_rate)
        self.along_track_m = out.target_s_m - self._target_start_m
        self.leg = out.target.segment
        depth, kind = self.depth(t), self.depth.kind
        if isinstance(self.path, CirclePath) and self.helix_depth_per_lap_m:
            depth, kind = self.helix_depth(), "helix"
        # the path's own rate at the target (curvature times its speed: 0 on a straight), as a LOS law's feed-forward
        path_rate = min(max(out.target.curvature_per_m * out.target_speed_mps, -1.0), 1.0)
        if isinstance(self.path, WaypointPath):  # the cross-track error as the LOS laws measure it: to the segment
            cross = self.path.leg_geometry(self.leg, meas.x, meas.y)[1]
        else:
            cross = self.path.geometry(meas.x, meas.y)[1]
        return Setpoint(time=t, depth_m=depth, pitch_rad=0.0, heading_rad=wrap_angle(out.heading_ref_rad),
                        yaw_rate_ff_rad_s=path_rate, surge_speed_mps=speed,
                        cross_track_error_m=cross, along_track_m=self.along_track_m,
                        depth_profile=kind, los_target_north_m=out.target.north_m,
                        los_target_east_m=out.target.east_m, path_leg=self.leg, commands_rudder_and_thrust=True,
                        rudder_rad=out.rudder_rad,
                        thrust_n=out.thrust_n, target_s_m=out.target_s_m, target_speed_mps=out.target_speed_mps,
                        along_track_error_m=out.along_track_error_m,
                        target_cross_track_m=out.cross_track_error_m)


def guidance_defaults(vehicle_rating_m: float) -> dict:
    """Every guidance setting's default by name, ``depth_rating_m`` the vehicle's rating [m] (node parameters)."""
    return GuidanceSettings(depth_rating_m=vehicle_rating_m).as_dict()


def build_guidance(settings: GuidanceSettings | dict, vehicle_rating_m: float | None = None,
                   plant_parameters=None) -> Guidance:
    """The guidance core from its settings; raises GuidanceConfigError naming the value.

    ``settings``: a :class:`GuidanceSettings`, or a mapping read into one (every key known,
    ``depth_rating_m`` among them). ``vehicle_rating_m`` [m], the plant parameters'
    ``depth_rating``: ``depth_rating_m`` (the deepest depth guidance may ask) may not exceed it.
    None only for settings already checked against the vehicle (a loaded scenario's).
    ``plant_parameters``: what the Lyapunov follower is told of the plant (an
    :class:`infante_sim.params.InfanteParameters`; None: the package's ``infante_params.yaml``).
    """
    s = settings if isinstance(settings, GuidanceSettings) else GuidanceSettings.from_mapping(settings)
    if vehicle_rating_m is not None and not s.depth_rating_m <= vehicle_rating_m:
        raise GuidanceConfigError(f"depth_rating_m = {s.depth_rating_m!r} m exceeds the vehicle's depth "
                                  f"rating {vehicle_rating_m:g} m (infante_params.yaml: depth_rating)")
    depth = DepthProfile(kind=s.depth_profile, depth_m=s.depth_m, final_m=s.depth_final_m,
                         start_s=s.depth_start_s, amplitude_m=s.pulse_amplitude_m,
                         period_s=s.pulse_period_s, rate_mps=s.depth_rate_mps,
                         steps=steps_from_flat(s.depth_steps) if s.depth_profile == "steps" else (),
                         depth_rating_m=s.depth_rating_m)
    speed = SpeedProfile(s.speed_mps, s.speed_final_mps, s.speed_ramp_start_s,
                         s.speed_ramp_end_s)
    if s.path not in PATHS:
        raise GuidanceConfigError(f"path = {s.path!r} is not one of {PATHS}")
    path = None
    if s.path == "helix":
        _check("depth_final_m", s.depth_final_m, 0.0, s.depth_rating_m, "m")
    fillet = s.fillet_radius_m
    if s.guidance_law == "lyapunov" and not fillet and s.path in ("waypoints", "lawnmower"):
        # a virtual target needs a tangent that does not jump: sharp corners rounded at the turning radius
        fillet = s.turn_radius_m if s.turn_radius_m else 30.0
    if s.path in ("circle", "helix"):
        path = CirclePath(s.circle_center_north_m, s.circle_center_east_m, s.circle_radius_m,
                          s.circle_clockwise, s.lookahead_m)
    elif s.path == "waypoints":
        flat = s.waypoints
        if len(flat) % 2:
            raise GuidanceConfigError(f"waypoints must be (north, east) pairs, got {len(flat)} numbers")
        path = WaypointPath(tuple((float(flat[i]), float(flat[i + 1])) for i in range(0, len(flat), 2)),
                            s.acceptance_radius_m, s.lookahead_m, fillet)
    elif s.path == "lawnmower":
        path = WaypointPath(lawnmower_waypoints(s.lawnmower_start_north_m, s.lawnmower_start_east_m,
                                                s.lawnmower_heading_rad, s.lawnmower_leg_length_m,
                                                s.lawnmower_spacing_m, s.lawnmower_legs,
                                                s.lawnmower_turn_right),
                            s.acceptance_radius_m, s.lookahead_m, fillet)
    if s.guidance_law not in GUIDANCE_LAWS:
        raise GuidanceConfigError(f"guidance_law = {s.guidance_law!r} is not one of {GUIDANCE_LAWS}")
    follower = None
    if s.guidance_law == "lyapunov":
        if plant_parameters is None:
            from infante_sim.params import load_parameters

            plant_parameters = load_parameters()
        gains = FollowerGains(**{f.name: getattr(s, f"follower_{f.name}") for f in dataclasses.fields(FollowerGains)})
        follower = (gains, HorizontalModel.from_parameters(plant_parameters))
    los = LineOfSight(s.guidance_law if s.guidance_law in LOS_LAWS else "los", s.lookahead_m, s.alos_gain,
                      s.ilos_sigma, s.los_max_correction_rad, s.los_adapt_band_m)
    return Guidance(depth, speed, path, s.heading_rad, los, s.crab_compensation,
                    s.helix_depth_per_lap_m if s.path == "helix" else 0.0, s.turn_radius_m,
                    CrabFilter(s.crab_filter_bandwidth_rad_s), follower, s.period_s)
