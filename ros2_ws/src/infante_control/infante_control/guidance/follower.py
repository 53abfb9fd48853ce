r"""The seed's path follower: a virtual target, Lyapunov design and adaptive backstepping to the rudder (no rclpy).

The seed's conclusions: "Lyapunov theory and backstepping concept have been used to develop
path following controller for an AUV where the coupling of rudder angle between sway motion and
yaw motion has been considered. Also the control of forward motion i.e. surge motion is
included. The gains of the controller are also adapted according to the error derived while
following the path." This module is that controller, after Lapierre, Soetanto and Pascoal (CDC
2003; Ocean Engineering 34, 2007) for the virtual target and the kinematic Lyapunov function,
and adaptive backstepping with projection (Krstic, Kanellakopoulos and Kokotovic, 1995; Aguiar
and Hespanha, IEEE TAC 52(8), 2007) for the yaw and surge dynamics. It commands the rudder and
the thrust itself; the depth controller (MPC or gain-scheduled) keeps the bow and stern planes.

Frames and signs: NED positions [m]; compass angles (0 = north, clockwise positive) [rad]; body
FRD velocities u, v [m/s] over ground and yaw rate r [rad/s]; the path's curvature kappa is
positive for a right turn [1/m]; errors are taken in the frame of the virtual target, x along
the path's tangent, y to its right (the house's cross-track sign).

**The virtual target.** A point at path parameter ``s`` (arc length [m]) with its own speed
law. With p_F(s), the tangent psi_F(s), kappa(s), the errors of the vehicle's centre of gravity
``[s1, y1] = R(psi_F)^T (p - p_F)`` (along, across), its ground speed U = sqrt(u^2 + v^2) and course
chi = psi + beta, beta = atan2(v, u) the crab (sideslip and current), chi_e = chi - psi_F::

    s1' = kappa s' y1 + U cos(chi_e) - s'
    y1' = -kappa s' s1 + U sin(chi_e)

    target speed law:  s' = U cos(chi_e^) + k_s s1      (clipped to +-MAX_TARGET_SPEED_MPS)

where chi_e^ = psi + beta^ - psi_F takes the filtered crab beta^ (a second-order tracking filter
on atan2(v, u), :class:`~.laws.CrabFilter`, whose rate beta^' is part of its state). The target
is ahead of the vehicle's projection when the vehicle lags (s1 < 0) and waits for it, and
there is no closest point to compute: the initial distance to the path is not limited.

**The approach angle and the heading reference.** delta(y1) = -theta_a tanh(k_delta y1), 0 <
theta_a <= pi/2, so that y1 sin(delta) <= 0. The heading asked for is
psi_d = psi_F + delta - beta^ (the course the target's tangent and the approach angle want,
less the crab), its error psi~ = psi - psi_d (wrapped), so that chi_e^ - delta = psi~ exactly
(near a change of curvature psi_F + Delta takes psi_F's place: see D3).

**Step 1 (kinematics).** V1 = (s1^2 + y1^2) / 2 + psi~^2 / (2 k_g). With the yaw rate as a
virtual control, the reference

    r_d = psi_d' - k_psi psi~ - k_g U y1 sigma,    sigma = (sin chi_e^ - sin delta) / psi~ (cos delta at 0)
    psi_d' = kappa s' + delta' - beta^',   delta' = d delta/d y1 * (-kappa s' s1 + U sin chi_e^)

gives, with z = r - r_d,

    V1' = -k_s s1^2 + U y1 sin(delta) - (k_psi / k_g) psi~^2 + psi~ z / k_g + D1

where D1 collects what the crab filter has not yet caught (e_b = beta - beta^):
D1 = U s1 (cos chi_e - cos chi_e^) + U y1 (sin chi_e - sin chi_e^) + (psi~ / k_g) d delta/d y1
U (sin chi_e - sin chi_e^), each bounded by U abs(e_b) times an error.

**Step 2 (yaw and sway dynamics, to the rudder).** The sway and yaw equations of the seed's
horizontal model, solved for the accelerations through the mass matrix with its added-mass
coupling (Y_rdot, N_vdot), give the yaw acceleration in which the rudder acts twice: through its
moment N_dr and through its sway force Y_dr carried into yaw by the coupling of the mass matrix
(the seed's "coupling of rudder angle between sway motion and yaw motion")::

    r' = a_v u v + a_r u r + q(v, r) + a_0 + b u^2 delta_r
    [a_v, a_r, b] = [M^-1]_{r,:} . ([Y_uv, Y_ur - m, Y_dr], [N_uv, N_ur, N_dr])

(u the speed through the water, q the cross-flow terms Y_vv, N_vv, Y_rr, N_rr, a_0 a bias the
model does not have: roll coupling, a current's shear). The rudder, with the estimates ^, is

    delta_r = (r_d' - a_v^ u v^ - a_r^ u r_d - q(v^, r) - a_0^ - psi~ - k_z z) / (b^ u^2)

where v^ is the sway velocity *through the water* from an internal model, the sway equation run
on the measured yaw rate and the servo-lagged rudder (:meth:`PathFollower._sway_through_water`:
a DVL measures the sway over ground, which a 0.3 m/s current shifts by as much as its speed, and
its noise times a_v / b would be a degree of rudder), and r_d' is r_d's derivative, written out
along the kinematics (:meth:`PathFollower._yaw_rate_reference`). The yaw damping a_r u z is not
cancelled but kept (a_r < 0: it is the hull's own). With it,

    V2 = V1 + z^2 / (2 k_g) + sum_i (theta_i - theta_i^)^2 / (2 k_g gamma_i)
    V2' = -k_s s1^2 + U y1 sin(delta) - (k_psi / k_g) psi~^2 - ((k_z - a_r u) / k_g) z^2 + D1 + D2 + D3 <= D1 + D2 + D3

for the adaptation laws (with projection onto the box theta_i in [lo_i, hi_i], which keeps each
coefficient's sign and b away from zero, and only adds non-positive terms)::

    a_v^' = gamma_v u v^ z,   a_r^' = gamma_r u r_d z,   a_0^' = gamma_0 z,   b^' = gamma_b u^2 delta_r z

D2 = (z / k_g) (a_v u (v - v^) + q(v, r) - q(v^, r) + r_d'(true) - r_d'(computed)): the internal
sway model's error and what r_d' takes from the estimates (the crab rate for the sideslip's, the
speed profile's rate for the speed's). D3 = U y1 (sin(psi~ + delta + Delta) - sin(psi~ + delta))
(+ its share in D1's terms): the heading reference follows not the path's tangent psi_F but a
windowed tangent psi_F + Delta, whose rate is the path's curvature averaged over
``curvature_window_m`` around the target (kappa_w, :meth:`PathFollower._windowed_curvature`)
instead of the step where an arc meets a line, which no yaw rate can follow; Delta' = (kappa_w -
kappa) s', and Delta = 0 wherever the curvature is constant across the window (a circle, a
straight, away from a corner's ends): there D3 = 0.

**Surge.** (m - X_udot) u' = X_uu u abs(u) + X_vv v^2 + X_rr r^2 + m v r + T. With e_u = u - u_d
(u_d the mission's speed profile) and the drag coefficient and a thrust bias adapted,

    T = (m - X_udot)(u_d' - k_u e_u) - X_uu^ u|u| - (X_vv v^2 + X_rr r^2 + m v r) - T_0^
    X_uu^' = gamma_X u|u| e_u,   T_0^' = gamma_T e_u
    Vu = (m - X_udot) e_u^2 / 2 + (X_uu - X_uu^)^2 / (2 gamma_X) + (T_0 - T_0^)^2 / (2 gamma_T)
    Vu' = -k_u (m - X_udot) e_u^2

The target is coupled to the surge through its speed law: it moves at the vehicle's projected
speed, plus k_s s1; the mission sets the vehicle's speed, and the formation's coordination
(issue 43) the vehicle's, through u_d.

**Where V' <= 0 holds (the assumptions).** (i) D1 = 0 when the crab is steady (a straight line or
a steady turn, any constant current) and the filter has caught it; D2 = 0 when the sway is steady
and the internal sway model right; D3 = 0 away from a change of curvature; otherwise V2' <= 0
outside a neighbourhood of zero whose size scales with abs(e_b), the sway model's error and the
curvature's change within the window. (ii) The rudder within its limit and rate, the thrust within
its limits and the yaw-rate reference within the turning limit (abs(r_d) <= U / turn_radius_m):
while one of them clips, the adaptation holds and V2 may grow (a turn at full rudder). (iii) The
forward speed within the model's range, 0.5-3.0 m/s (u^2 b bounded away from zero; below it the
follower holds the rudder at zero). (iv) 0 < theta_a <= pi/2, k_s, k_delta, k_psi, k_z, k_g > 0,
adaptation rates >= 0, and bounds that contain the true coefficients (sign kept). (v) The servo
(0.1 s) and the sample period (0.1 s) fast against the heading loop (its poles near -0.7 and -5
rad/s at 2 m/s): the design is continuous-time and flown sampled. tests/test_follower.py checks
V2' along closed-loop trajectories of the 6-DOF plant.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from infante_core.frames import wrap_angle
from infante_core.samples import OdometrySample

from infante_control.guidance.curves import Curve, PathPoint
from infante_control.guidance.laws import CrabFilter
from infante_control.guidance.settings import GuidanceConfigError
from infante_control.guidance.settings import check as _check

#: The fastest the virtual target moves along the path, either way [m/s] (twice the top speed).
MAX_TARGET_SPEED_MPS = 8.0
#: Below this speed through the water [m/s] the rudder has no authority to speak of: it is held at zero.
MIN_STEERING_SPEED_MPS = 0.5


@dataclasses.dataclass(frozen=True)
class FollowerGains:
    """The follower's gains (see the module docstring for each one's place in V and V').

    ``approach_angle_rad`` theta_a, in (0, pi/2]; ``approach_gain_per_m`` k_delta [1/m];
    ``target_gain_per_s`` k_s [1/s]; ``heading_gain_per_s`` k_psi [1/s]; ``yaw_rate_gain_per_s``
    k_z [1/s]; ``coupling_gain`` k_g [rad^2/m^2], the weight of the heading errors against the
    distances in V; ``surge_gain_per_s`` k_u [1/s]; ``adaptation_rate`` scales every adaptation
    gain (0: no adaptation; 1: the rates of :data:`ADAPTATION_RATES`); ``adaptation_bound`` the
    box each adapted coefficient stays in, as a fraction of its nominal value (its sign kept);
    ``crab_filter_rad_s`` the bandwidth of the crab's tracking filter (:class:`~.laws.CrabFilter`) [rad/s].
    """

    approach_angle_rad: float = 1.0
    approach_gain_per_m: float = 0.05
    target_gain_per_s: float = 1.5
    heading_gain_per_s: float = 0.5
    yaw_rate_gain_per_s: float = 1.0
    coupling_gain: float = 0.002
    surge_gain_per_s: float = 0.5
    adaptation_rate: float = 1.0
    adaptation_bound: float = 0.6
    crab_filter_rad_s: float = 0.5
    curvature_window_m: float = 10.0

    def __post_init__(self) -> None:
        if not (isinstance(self.approach_angle_rad, (int, float)) and math.isfinite(self.approach_angle_rad)
                and 0.0 < self.approach_angle_rad <= math.pi / 2):
            raise GuidanceConfigError(f"follower_approach_angle_rad = {self.approach_angle_rad!r} rad is outside "
                                      "(0, pi/2]: beyond pi/2 the approach angle turns away from the path and "
                                      "y1 sin(delta) <= 0, on which V' rests, fails")
        for name, low, high, unit in (("approach_gain_per_m", 1e-4, 10.0, "1/m"),
                                      ("target_gain_per_s", 1e-3, 10.0, "1/s"),
                                      ("heading_gain_per_s", 1e-3, 10.0, "1/s"),
                                      ("yaw_rate_gain_per_s", 1e-3, 50.0, "1/s"),
                                      ("coupling_gain", 1e-6, 10.0, "rad^2/m^2"),
                                      ("surge_gain_per_s", 1e-3, 10.0, "1/s"),
                                      ("adaptation_rate", 0.0, 1e3, "-"),
                                      ("adaptation_bound", 0.0, 0.9, "-"),
                                      ("crab_filter_rad_s", 0.01, 10.0, "rad/s"),
                                      ("curvature_window_m", 0.0, 40.0, "m")):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) \
                    or not low <= value <= high:
                why = " (a gain of V' must be positive)" if low > 0 and isinstance(value, (int, float)) \
                    and not isinstance(value, bool) and math.isfinite(value) and value <= 0 else ""
                raise GuidanceConfigError(f"follower_{name} = {value!r} {unit} is outside [{low}, {high}] {unit}{why}")


#: Adaptation gains at ``adaptation_rate`` 1: yaw model a_v [1/m], a_r [1/m], a_0 [rad/s^2], b [rad/m^2 per rad]
#: (the regressors' units make each a rate per unit of z times its regressor), surge X_uu [kg/m], T_0 [N].
ADAPTATION_RATES = {"a_v": 20.0, "a_r": 20.0, "a_0": 0.05, "b": 0.2, "X_uu": 20.0, "T_0": 50.0}
#: Bounds of the biases (no nominal value to scale): yaw acceleration [rad/s^2], thrust [N].
BIAS_BOUNDS = {"a_0": 0.05, "T_0": 150.0}


@dataclasses.dataclass(frozen=True)
class HorizontalModel:
    """The follower's model of the plant: the yaw-acceleration and surge coefficients from the plant parameters.

    Built by :meth:`from_parameters` from an :class:`infante_sim.params.InfanteParameters` (the
    coefficients the controller is told, not necessarily the plant's): r' = a_v u v + a_r u r +
    q_vv v|v| + q_rr r|r| + b u^2 delta_r [rad/s^2]; the surge mass m - X_udot [kg], X_uu [kg/m],
    X_vv [kg/m], X_rr [kg m], the mass m [kg]; fin and thrust limits.
    """

    a_v: float
    a_r: float
    q_vv: float
    q_rr: float
    b: float
    sway_v: float
    sway_r: float
    sway_vv: float
    sway_rr: float
    sway_b: float
    surge_mass: float
    mass: float
    X_uu: float
    X_vv: float
    X_rr: float
    fin_limit: float
    fin_rate_limit: float
    fin_time_constant: float
    thrust_min: float
    thrust_max: float

    @classmethod
    def from_parameters(cls, p) -> HorizontalModel:
        """The model of an :class:`infante_sim.params.InfanteParameters` (dimensional, SI)."""
        mass_matrix = np.array([[p.mass - p.Y_vdot, -p.Y_rdot], [-p.N_vdot, p.inertia_z - p.N_rdot]])
        sway_row, yaw_row = np.linalg.inv(mass_matrix)  # [v', r'] = rows . (Y, N)

        def yaw(y: float, n: float) -> float:
            return float(yaw_row[0] * y + yaw_row[1] * n)

        def sway(y: float, n: float) -> float:
            return float(sway_row[0] * y + sway_row[1] * n)
        return cls(a_v=yaw(p.Y_uv, p.N_uv), a_r=yaw(p.Y_ur - p.mass, p.N_ur), q_vv=yaw(p.Y_vv, p.N_vv),
                   q_rr=yaw(p.Y_rr, p.N_rr), b=yaw(p.Y_dr, p.N_dr),
                   sway_v=sway(p.Y_uv, p.N_uv), sway_r=sway(p.Y_ur - p.mass, p.N_ur), sway_vv=sway(p.Y_vv, p.N_vv),
                   sway_rr=sway(p.Y_rr, p.N_rr), sway_b=sway(p.Y_dr, p.N_dr),
                   surge_mass=p.mass - p.X_udot, mass=p.mass, X_uu=p.X_uu, X_vv=p.X_vv, X_rr=p.X_rr,
                   fin_limit=p.fin_limit, fin_rate_limit=p.fin_rate_limit, fin_time_constant=p.fin_time_constant,
                   thrust_min=p.thrust_min, thrust_max=p.thrust_max)


class Adapted:
    """One adapted coefficient: its estimate, the box it is projected on [low, high], its rate."""

    __slots__ = ("name", "value", "low", "high", "rate")

    def __init__(self, name: str, nominal: float, low: float, high: float, rate: float):
        self.name, self.value, self.low, self.high, self.rate = name, float(nominal), float(low), float(high), rate

    @classmethod
    def around(cls, name: str, nominal: float, fraction: float, rate: float) -> Adapted:
        """A coefficient adapted within ``nominal`` * (1 +- ``fraction``) (its sign kept)."""
        a, b = nominal * (1.0 - fraction), nominal * (1.0 + fraction)
        return cls(name, nominal, min(a, b), max(a, b), rate)

    def update(self, derivative: float, dt: float) -> None:
        """theta^ += rate * derivative * dt, projected on the box (the update stops at a bound it points past)."""
        self.value = min(max(self.value + self.rate * derivative * dt, self.low), self.high)


@dataclasses.dataclass(frozen=True)
class FollowerOutput:
    """One sample of the follower: commands, references, the virtual target, the Lyapunov function."""

    rudder_rad: float
    thrust_n: float
    heading_ref_rad: float
    yaw_rate_ref_rad_s: float
    yaw_rate_ref_rate_rad_s2: float  # r_d', as the backstepping computed it (0 while the turning limit clips)
    target: PathPoint
    target_s_m: float
    target_speed_mps: float
    along_track_error_m: float  # s1
    cross_track_error_m: float  # y1
    heading_error_rad: float  # psi~
    yaw_rate_error_rad_s: float  # z
    approach_angle_rad: float  # delta
    surge_error_mps: float  # e_u
    lyapunov: float  # V2 without the parameter terms (the controller cannot know them)
    lyapunov_rate_bound: float  # -W, the negative-definite part of V2' (<= 0)
    saturated: bool  # the rudder, its rate, the thrust or the turning limit clipped this sample


class PathFollower:
    """The controller of the module docstring, sampled every ``period_s``.

    Parameters
    ----------
    curve : Curve
        The path, by arc length.
    model : HorizontalModel
        What the controller is told of the plant.
    gains : FollowerGains
    period_s : float
        Sample period [s]; between samples :meth:`step` returns the held output.
    turn_radius_m : float
        The tightest turn the yaw-rate reference asks for (``|r_d| <= U / turn_radius_m``) [m].
    start_s_m : float
        The virtual target's path parameter at the start [m] (:meth:`Curve.start_parameter`).
    """

    def __init__(self, curve: Curve, model: HorizontalModel, gains: FollowerGains | None = None,
                 period_s: float = 0.1, turn_radius_m: float = 30.0, start_s_m: float = 0.0):
        _check("period_s", period_s, 1e-3, 1.0, "s")
        _check("turn_radius_m", turn_radius_m, 5.0, 1e4, "m")
        self.curve, self.model = curve, model
        self.gains = gains if gains is not None else FollowerGains()
        self.period_s, self.turn_radius_m = float(period_s), float(turn_radius_m)
        self.crab = CrabFilter(self.gains.crab_filter_rad_s)
        g = self.gains
        frac, rate = g.adaptation_bound, g.adaptation_rate
        self.adapted = {
            "a_v": Adapted.around("a_v", model.a_v, frac, rate * ADAPTATION_RATES["a_v"]),
            "a_r": Adapted.around("a_r", model.a_r, frac, rate * ADAPTATION_RATES["a_r"]),
            "a_0": Adapted("a_0", 0.0, -BIAS_BOUNDS["a_0"], BIAS_BOUNDS["a_0"], rate * ADAPTATION_RATES["a_0"]),
            "b": Adapted.around("b", model.b, frac, rate * ADAPTATION_RATES["b"]),
            "X_uu": Adapted.around("X_uu", model.X_uu, frac, rate * ADAPTATION_RATES["X_uu"]),
            "T_0": Adapted("T_0", 0.0, -BIAS_BOUNDS["T_0"], BIAS_BOUNDS["T_0"], rate * ADAPTATION_RATES["T_0"]),
        }
        self.s_m = float(start_s_m)  # the virtual target's path parameter [m]
        self.heading_offset_rad = 0.0  # the windowed tangent (whose rate is kappa_ref s') less the path's [rad]
        self.sway_mps = 0.0  # the internal model's sway through the water [m/s]
        self.rudder_servo_rad = 0.0  # the internal model's rudder (the servo's lag on the command) [rad]
        self.rudder_rad = 0.0
        self.thrust_n = 0.0
        self._last_time: float | None = None
        self._due: float | None = None
        self.output: FollowerOutput | None = None

    # ------------------------------------------------------------------ the law
    def step(self, t: float, meas: OdometrySample, speed_ref_mps: float, speed_ref_rate_mps2: float) -> FollowerOutput:
        """The commands at sim time ``t`` [s] for the navigation sample ``meas`` (NED/FRD, over ground).

        ``speed_ref_mps`` u_d [m/s] and ``speed_ref_rate_mps2`` its rate u_d' [m/s^2] (the mission's
        speed profile). Between two sample instants the last output is returned unchanged.
        """
        if self.output is not None and self._due is not None and t < self._due - 1e-9:
            return self.output
        dt = self.period_s if self._last_time is None else min(max(t - self._last_time, 0.0), 1.0)
        first = self._last_time is None
        self._last_time = t
        self._due = (math.floor(t / self.period_s + 1e-9) + 1) * self.period_s
        g, mdl = self.gains, self.model
        u_water = meas.scheduling_speed_mps
        u_g, v_g, r, psi = meas.u, meas.v, meas.r, meas.psi
        # --- the sway through the water (the internal model) and the crab over ground (beta^, beta^', beta^'')
        v_hat = self._sway_through_water(meas, dt, first)
        rate_before = self.crab.rate_rad_s
        beta = self.crab.update(math.atan2(v_g, u_g), u_g, 0.0 if first else dt)
        beta = 0.0 if beta is None else beta
        beta_rate = self.crab.rate_rad_s
        beta_acc = 0.0 if first or dt <= 0 else (beta_rate - rate_before) / dt
        speed = max(math.hypot(u_g, v_g), 1e-3)  # U over ground [m/s]
        # --- the target and the errors in its frame
        target = self.curve.at(self.s_m)
        c, s = math.cos(target.tangent_rad), math.sin(target.tangent_rad)
        dn, de = meas.x - target.north_m, meas.y - target.east_m
        s1, y1 = c * dn + s * de, -s * dn + c * de
        kappa = target.curvature_per_m
        kappa_ref, kappa_ref_slope = self._windowed_curvature(self.s_m)
        k_th, k_d = g.approach_angle_rad, g.approach_gain_per_m
        th = math.tanh(k_d * y1)
        delta = -k_th * th
        offset = self.heading_offset_rad  # the windowed tangent less the path's (0 away from a change of curvature)
        psi_d = wrap_angle(target.tangent_rad + offset + delta - beta)
        psi_err = wrap_angle(psi - psi_d)
        chi_e = psi_err + delta + offset  # chi_e^ = psi + beta^ - psi_F, continuous with psi~
        s_dot_raw = speed * math.cos(chi_e) + g.target_gain_per_s * s1
        s_dot = min(max(s_dot_raw, -MAX_TARGET_SPEED_MPS), MAX_TARGET_SPEED_MPS)
        r_d, r_d_dot, sigma = self._yaw_rate_reference(s1, y1, chi_e, delta, th, psi_err, speed, kappa, s_dot,
                                                        s_dot_raw == s_dot, r, beta_rate, beta_acc,
                                                        speed_ref_rate_mps2, kappa_ref, kappa_ref_slope, offset)
        r_max = speed / self.turn_radius_m
        clipped_rate = abs(r_d) > r_max
        if clipped_rate:
            r_d, r_d_dot = math.copysign(r_max, r_d), 0.0
        z = r - r_d
        # --- the rudder (backstepping through the yaw equation; the rudder's moment and its sway force)
        a = self.adapted
        u_w = max(u_water, 0.0)
        gain = a["b"].value * u_w * u_w
        saturated = clipped_rate
        if u_w < MIN_STEERING_SPEED_MPS:
            rudder_raw = 0.0
            saturated = True
        else:
            cross_flow = mdl.q_vv * v_hat * abs(v_hat) + mdl.q_rr * r * abs(r)
            rudder_raw = (r_d_dot - a["a_v"].value * u_w * v_hat - a["a_r"].value * u_w * r_d - cross_flow
                          - a["a_0"].value - psi_err - g.yaw_rate_gain_per_s * z) / gain
        step_most = mdl.fin_rate_limit * dt if not first else mdl.fin_limit
        rudder = min(max(rudder_raw, -mdl.fin_limit, self.rudder_rad - step_most), mdl.fin_limit,
                     self.rudder_rad + step_most)
        saturated = saturated or abs(rudder - rudder_raw) > 1e-12
        # --- surge (backstepping on the surge equation, drag and a thrust bias adapted)
        e_u = u_water - speed_ref_mps
        coupling = mdl.X_vv * v_hat * v_hat + mdl.X_rr * r * r + mdl.mass * v_hat * r
        thrust_raw = (mdl.surge_mass * (speed_ref_rate_mps2 - g.surge_gain_per_s * e_u)
                      - a["X_uu"].value * u_water * abs(u_water) - coupling - a["T_0"].value)
        thrust = min(max(thrust_raw, mdl.thrust_min), mdl.thrust_max)
        thrust_saturated = thrust != thrust_raw
        # --- adaptation (held while a limit clips: what a clipped sample shows is not the model's error)
        if not first and not saturated:
            a["a_v"].update(u_w * v_hat * z, dt)
            a["a_r"].update(u_w * r_d * z, dt)
            a["a_0"].update(z, dt)
            a["b"].update(u_w * u_w * rudder * z, dt)
        if not first and not thrust_saturated:
            a["X_uu"].update(u_water * abs(u_water) * e_u, dt)
            a["T_0"].update(e_u, dt)
        # --- the target moves
        self.s_m += s_dot * dt
        if kappa_ref_slope == 0.0 and abs(kappa_ref - kappa) < 1e-9:  # the curvature constant across the window
            self.heading_offset_rad = 0.0
        else:  # the windowed tangent turns at kappa_ref s', the path's at kappa s'
            self.heading_offset_rad = wrap_angle(offset + (kappa_ref - kappa) * s_dot * dt)
        self.rudder_rad, self.thrust_n = rudder, thrust
        kg = g.coupling_gain
        lyapunov = 0.5 * (s1 * s1 + y1 * y1) + (psi_err * psi_err + z * z) / (2 * kg)
        rate_bound = (-g.target_gain_per_s * s1 * s1 + speed * y1 * math.sin(delta)
                      - g.heading_gain_per_s / kg * psi_err * psi_err
                      - (g.yaw_rate_gain_per_s - a["a_r"].value * u_w) / kg * z * z)
        self.output = FollowerOutput(
            rudder_rad=rudder, thrust_n=thrust, heading_ref_rad=psi_d, yaw_rate_ref_rad_s=r_d,
            yaw_rate_ref_rate_rad_s2=r_d_dot, target=target,
            target_s_m=self.s_m, target_speed_mps=s_dot, along_track_error_m=s1, cross_track_error_m=y1,
            heading_error_rad=psi_err, yaw_rate_error_rad_s=z, approach_angle_rad=delta, surge_error_mps=e_u,
            lyapunov=lyapunov, lyapunov_rate_bound=rate_bound, saturated=saturated or thrust_saturated)
        return self.output

    def _sway_through_water(self, meas: OdometrySample, dt: float, first: bool) -> float:
        """The sway velocity through the water [m/s]: the sway equation run as an internal model.

        v^' = sway_v u v^ + sway_r u r + sway_vv v^|v^| + sway_rr r|r| + sway_b u^2 delta~, driven by
        the measured yaw rate r and the rudder delta~ the servo has reached (its first-order lag on
        the last command). A DVL measures the sway over ground, which a current shifts by as much
        as its speed; the yaw equation's sway terms want it through the water. The model is
        stable (sway_v u < 0) and needs no measurement of v; its errors reach the yaw equation
        through a_v u v^, which is adapted.
        """
        m = self.model
        if first or dt <= 0:
            return self.sway_mps
        u = max(meas.scheduling_speed_mps, 0.0)
        r, v = meas.r, self.sway_mps
        n = max(1, math.ceil(dt / 0.02))  # sub-steps: the sway pole is near -1.6 rad/s at 2 m/s
        h = dt / n
        servo = self.rudder_servo_rad
        for _ in range(n):
            servo += (self.rudder_rad - servo) * min(h / m.fin_time_constant, 1.0)
            v += h * (m.sway_v * u * v + m.sway_r * u * r + m.sway_vv * v * abs(v) + m.sway_rr * r * abs(r)
                      + m.sway_b * u * u * servo)
        self.rudder_servo_rad, self.sway_mps = servo, v
        return v

    def _windowed_curvature(self, s: float) -> tuple[float, float]:
        """The curvature averaged over [s - L/2, s + L/2] (L = ``curvature_window_m``) [1/m], and d/ds of it [1/m^2].

        A path's curvature steps where an arc meets a line; no yaw rate can follow a step, and
        the exact law meets it with a full rudder and 0.42 m past the new line (the lawnmower's
        50 m corners). The yaw-rate reference takes the curvature averaged over a window centred
        on the target instead, a ramp the vehicle can fly; the slope of a box average is exact,
        (kappa(s + L/2) - kappa(s - L/2)) / L, so r_d' stays the derivative of r_d. The average is
        exact: the tangent's turn across the window over L (a turn below pi: the window is at most
        40 m, and the tightest arc the guidance accepts, 15 m, turns 2.7 rad over it).
        """
        window = self.gains.curvature_window_m
        if window <= 0.0:
            return self.curve.at(s).curvature_per_m, 0.0
        behind, ahead = self.curve.at(s - window / 2), self.curve.at(s + window / 2)
        # the integral of the curvature over the window is the tangent's turn across it (exact)
        average = wrap_angle(ahead.tangent_rad - behind.tangent_rad) / window
        return average, (ahead.curvature_per_m - behind.curvature_per_m) / window

    def _yaw_rate_reference(self, s1, y1, chi_e, delta, th, psi_err, speed, kappa, s_dot, s_dot_free, r, beta_rate,
                            beta_acc, speed_rate, kappa_ref, kappa_ref_slope, offset):
        """r_d, its derivative r_d' along the kinematics, and sigma (see the module docstring).

        r_d = kappa s' + delta' - beta^' - k_psi psi~ - k_g U y1 sigma. Its derivative takes
        chi_e^' = r + beta^' - kappa s', U' = the speed profile's rate, kappa' = 0 (within a segment).
        """
        g = self.gains
        k_th, k_d, kg = g.approach_angle_rad, g.approach_gain_per_m, g.coupling_gain
        sech2 = 1.0 - th * th
        d_delta = -k_th * k_d * sech2  # d delta / d y1
        dd_delta = 2.0 * k_th * k_d * k_d * th * sech2  # d^2 delta / d y1^2
        sin_chi, cos_chi = math.sin(chi_e), math.cos(chi_e)
        s1_dot = kappa * s_dot * y1 + speed * cos_chi - s_dot
        y1_dot = -kappa * s_dot * s1 + speed * sin_chi
        delta_dot = d_delta * y1_dot
        # sigma = (sin(psi~ + delta) - sin delta) / psi~ and its partial derivatives (a series near psi~ = 0);
        # psi~ + delta is chi_e^ less the windowed tangent's offset (what the offset adds is D3)
        sin_d, cos_d = math.sin(delta), math.cos(delta)
        sin_s, cos_s = math.sin(chi_e - offset), math.cos(chi_e - offset)
        if abs(psi_err) > 1e-4:
            sigma = (sin_s - sin_d) / psi_err
            d_sigma_dpsi = (cos_s * psi_err - (sin_s - sin_d)) / (psi_err * psi_err)
            d_sigma_ddelta = (cos_s - cos_d) / psi_err
        else:
            sigma = cos_d - 0.5 * psi_err * sin_d - psi_err * psi_err * cos_d / 6.0
            d_sigma_dpsi = -0.5 * sin_d - psi_err * cos_d / 3.0
            d_sigma_ddelta = -sin_d - 0.5 * psi_err * cos_d
        psi_d_dot = kappa_ref * s_dot + delta_dot - beta_rate
        r_d = psi_d_dot - g.heading_gain_per_s * psi_err - kg * speed * y1 * sigma
        # derivatives along the kinematics
        chi_dot = r + beta_rate - kappa * s_dot
        psi_err_dot = r - psi_d_dot
        s_ddot = (speed_rate * cos_chi - speed * sin_chi * chi_dot + g.target_gain_per_s * s1_dot) if s_dot_free \
            else 0.0
        y1_ddot = -kappa * (s_ddot * s1 + s_dot * s1_dot) + speed_rate * sin_chi + speed * cos_chi * chi_dot
        delta_ddot = dd_delta * y1_dot * y1_dot + d_delta * y1_ddot
        sigma_dot = d_sigma_dpsi * psi_err_dot + d_sigma_ddelta * delta_dot
        psi_d_ddot = kappa_ref * s_ddot + kappa_ref_slope * s_dot * s_dot + delta_ddot - beta_acc
        r_d_dot = (psi_d_ddot - g.heading_gain_per_s * psi_err_dot
                   - kg * (speed_rate * y1 * sigma + speed * y1_dot * sigma + speed * y1 * sigma_dot))
        return r_d, r_d_dot, sigma
