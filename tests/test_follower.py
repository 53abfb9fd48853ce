"""The Lyapunov/backstepping path follower (issue 42): V along the 6-DOF plant's closed loop, convergence,
the adaptation's sign and box, r_d' against the derivative of r_d, bad gains refused, and the autopilots
flying the follower's rudder and thrust."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from infante_core.samples import OdometrySample
from test_faults import controller_node  # noqa: F401, F811 - the fixture

from infante_control.common.autopilot import SetpointError, direct_horizontal
from infante_control.guidance.core import Setpoint, build_guidance, guidance_defaults
from infante_control.guidance.curves import curve_of
from infante_control.guidance.follower import Adapted, FollowerGains, HorizontalModel, PathFollower
from infante_control.guidance.paths import CirclePath, WaypointPath
from infante_control.guidance.settings import GuidanceConfigError, GuidanceSettings
from infante_sim.params import load_parameters

PLANT = load_parameters()


def fly(duration_s: float, plant=None, controller: str = "gs", heading: float = 0.0, **guidance):
    """The follower on the 6-DOF plant with an autopilot keeping the planes: (guidance, [(t, FollowerOutput)])."""
    from infante_missions.campaign import make_autopilot
    from infante_missions.closed_loop import autopilot_measurement
    from infante_missions.scenario import load_scenario
    from infante_sim.simulator import Simulator

    scenario = load_scenario("circle_depth")
    scenario = dataclasses.replace(scenario, guidance=dict(scenario.guidance, guidance_law="lyapunov",
                                                           depth_profile="constant", **guidance))
    plant = plant or PLANT
    sim = Simulator(plant, dt=0.01, initial_depth=10.0, initial_speed=2.0, initial_heading=heading)
    autopilot = make_autopilot(controller, scenario)
    core = build_guidance(scenario.guidance, plant.depth_rating)  # told the nominal plant, whatever flies
    outputs = []
    for _ in range(int(round(duration_s / 0.1))):
        meas = autopilot_measurement(sim)
        sp = core.update(meas.time, meas.x, meas.y, math.atan2(meas.v, meas.u), meas.u, measurement=meas)
        command = autopilot.step(meas, sp)
        assert (command.rudder, command.thrust) == (sp.rudder_rad, sp.thrust_n)  # flown as the follower said
        sim.apply_command((command.bow, command.stern, command.rudder, command.thrust))
        outputs.append((meas.time, core.follower.output))
        for _ in range(10):
            sim.step()
    return core, outputs


@pytest.fixture(scope="module")
def off_the_line():
    """30 m to the left of a straight line heading along it, 150 s."""
    return fly(150.0, path="waypoints", waypoints=[0.0, 30.0, 2000.0, 30.0])


def test_v_never_grows_along_the_closed_loop_of_the_6dof_plant_while_nothing_clips(off_the_line):
    """V2 (without the parameter terms) of the follower on the simulator, from 30 m off a straight line:
    every unsaturated sample's V' <= 0 (a straight: no crab to catch, no curvature change), V falls by
    six orders of magnitude, and the bound -W it reports is <= 0."""
    _, outputs = off_the_line
    v = np.array([o.lyapunov for _, o in outputs])
    w = np.array([o.lyapunov_rate_bound for _, o in outputs])
    clipped = np.array([o.saturated for _, o in outputs])
    rate = np.diff(v) / 0.1
    free = ~clipped[1:] & ~clipped[:-1]
    assert free.sum() > 1000
    assert np.max(rate[free]) <= 1e-4, f"V grew at t = {outputs[int(np.argmax(np.where(free, rate, -1)))][0]} s"
    assert np.all(w <= 1e-12)
    assert v[-1] < 1e-6 * v[0]
    assert abs(outputs[-1][1].cross_track_error_m) < 0.05 and abs(outputs[-1][1].along_track_error_m) < 0.05


def test_from_100_m_off_and_facing_away_it_joins_the_circle_without_a_loop_or_an_overshoot():
    _, outputs = fly(200.0, heading=math.pi, circle_center_east_m=200.0)
    cross = np.array([o.cross_track_error_m for _, o in outputs])
    t = np.array([tt for tt, _ in outputs])
    assert cross[0] < -99.0  # the target's frame: 100 m to the left
    within = np.nonzero(np.abs(cross) <= 0.1)[0]
    assert len(within) and t[within[0]] < 120.0
    assert np.max(cross) < 0.2  # never past the path by more than the noise-free wobble
    assert np.all(np.abs(cross[t > 130.0]) < 0.1)


def kinematic_follower(path, window_m=0.0, v_sway=0.0, seconds=40.0, dt=0.01):
    """The follower on a kinematic vehicle whose yaw rate lags r_d (0.5 s) at 2 m/s: rows (t, r_d, r_d', clipped)."""
    gains = FollowerGains(adaptation_rate=0.0, curvature_window_m=window_m)
    x, y, psi, u, r = 0.0, 0.0, 0.3, 2.0, 0.0
    curve = curve_of(path, x, y)
    follower = PathFollower(curve, HorizontalModel.from_parameters(PLANT), gains, period_s=dt, turn_radius_m=10.0,
                            start_s_m=curve.start_parameter(x, y))
    rows = []
    for k in range(int(seconds / dt)):
        t = k * dt
        out = follower.step(t, OdometrySample(t, x, y, 10.0, 0.0, 0.0, psi, u, v_sway, 0.0, 0.0, 0.0, r, u), u, 0.0)
        rows.append((t, out.yaw_rate_ref_rad_s, out.yaw_rate_ref_rate_rad_s2, out.saturated))
        r += (out.yaw_rate_ref_rad_s - r) * dt / 0.5
        psi += r * dt
        x += (u * math.cos(psi) - v_sway * math.sin(psi)) * dt
        y += (u * math.sin(psi) + v_sway * math.cos(psi)) * dt
    return np.array(rows, dtype=float)


@pytest.mark.parametrize("path, window_m", [
    (WaypointPath(((0.0, 30.0), (2000.0, 30.0))), 0.0),
    (CirclePath(0.0, 100.0, 100.0, True), 0.0),
    (WaypointPath(((0.0, 0.0), (60.0, 0.0), (60.0, 300.0)), fillet_radius_m=30.0), 10.0),
], ids=["line", "circle", "corner with the curvature window"])
def test_the_backstepping_uses_the_true_derivative_of_the_yaw_rate_reference(path, window_m):
    """r_d' (written out along the kinematics) against the finite difference of r_d on a vehicle that
    flies the kinematics: they agree to 1 % of r_d''s size (a wrong term of r_d' is tens of %). Through a
    rounded corner, the windowed curvature's slope is part of it."""
    rows = kinematic_follower(path, window_m)
    fd = np.diff(rows[:, 1]) / 0.01
    mean = 0.5 * (rows[1:, 2] + rows[:-1, 2])
    free = (rows[1:, 3] == 0) & (rows[:-1, 3] == 0)
    assert free.sum() > 2500
    assert np.max(np.abs(fd - mean)[free]) <= 0.01 * np.max(np.abs(fd[free]))


def test_the_adaptation_moves_each_estimate_towards_the_plant_it_flies():
    """The plant's N_uv 30 % off what the follower is told: a_v^ moves from the nominal towards the
    plant's a_v (either sign of the error); its rudder 30 % weaker: b^ towards the weaker b. And every
    estimate stays in its box."""
    nominal = HorizontalModel.from_parameters(PLANT)
    for factor in (0.7, 1.3):
        plant = dataclasses.replace(PLANT, N_uv=PLANT.N_uv * factor)
        core, _ = fly(250.0, plant=plant)
        estimate = core.follower.adapted["a_v"].value
        true = HorizontalModel.from_parameters(plant).a_v
        assert (estimate - nominal.a_v) * (true - nominal.a_v) > 0, (factor, estimate, nominal.a_v, true)
        assert abs(estimate - nominal.a_v) > 0.05 * abs(true - nominal.a_v)
        assert all(a.low <= a.value <= a.high for a in core.follower.adapted.values())
    plant = dataclasses.replace(PLANT, N_dr=PLANT.N_dr * 0.7, Y_dr=PLANT.Y_dr * 0.7)
    core, _ = fly(250.0, plant=plant)
    weaker = HorizontalModel.from_parameters(plant).b
    assert (core.follower.adapted["b"].value - nominal.b) * (weaker - nominal.b) > 0


def test_with_a_coefficient_30_percent_off_adaptation_keeps_the_circle_and_without_it_does_not():
    """Y_uv 30 % low (the goal row's worst case without adaptation): steady cross-track with adaptation
    within 2x the nominal run's; with the adaptation rate 0 far beyond it."""
    plant = dataclasses.replace(PLANT, Y_uv=PLANT.Y_uv * 0.7)

    def steady_rms(core, outputs):
        t = np.array([tt for tt, _ in outputs])
        e = np.array([o.cross_track_error_m for _, o in outputs])
        return float(np.sqrt(np.mean(e[t > 250.0] ** 2)))

    nominal = steady_rms(*fly(400.0))
    adapted = steady_rms(*fly(400.0, plant=plant))
    fixed = steady_rms(*fly(400.0, plant=plant, follower_adaptation_rate=0.0))
    assert adapted <= 2.0 * max(nominal, 1e-3), (nominal, adapted)
    assert fixed > 5.0 * adapted, (fixed, adapted)


def test_the_projection_holds_each_estimate_in_its_box_and_keeps_its_sign():
    a = Adapted.around("b", -0.08, 0.6, 1.0)
    assert (a.low, a.high) == pytest.approx((-0.128, -0.032))
    a.update(1e9, 1.0)
    assert a.value == a.high < 0  # stopped at the bound, its sign kept
    a.update(-1e9, 1.0)
    assert a.value == a.low
    a.update(1.0, 0.001)
    assert a.low < a.value < a.high


@pytest.mark.parametrize("field, value, words", [
    ("approach_angle_rad", 1.8, "outside (0, pi/2]"),
    ("approach_angle_rad", 0.0, "outside (0, pi/2]"),
    ("heading_gain_per_s", -0.5, "must be positive"),
    ("yaw_rate_gain_per_s", 0.0, "must be positive"),
    ("coupling_gain", math.nan, "outside"),
    ("adaptation_rate", -1.0, "outside"),
    ("adaptation_bound", 0.95, "outside"),
    ("curvature_window_m", math.inf, "outside"),
])
def test_a_gain_that_would_void_the_lyapunov_argument_is_refused_naming_it(field, value, words):
    with pytest.raises(GuidanceConfigError) as err:
        FollowerGains(**{field: value})
    assert f"follower_{field} = " in str(err.value) and words in str(err.value)
    settings = dict(guidance_defaults(PLANT.depth_rating), guidance_law="lyapunov", **{f"follower_{field}": value})
    with pytest.raises(GuidanceConfigError, match=f"follower_{field}"):
        build_guidance(settings, PLANT.depth_rating)


def test_the_follower_rounds_sharp_corners_at_the_turning_radius_and_says_when_they_do_not_fit():
    """A virtual target needs a tangent that does not jump: sharp corners become arcs of turn_radius_m;
    a corner too tight for it is refused naming fillet_radius_m, and a curve of sharp segments too."""
    settings = dict(guidance_defaults(PLANT.depth_rating), guidance_law="lyapunov", path="lawnmower",
                    fillet_radius_m=0.0, turn_radius_m=25.0)
    assert build_guidance(settings, PLANT.depth_rating).path.fillet_radius_m == 25.0
    assert build_guidance(dict(settings, guidance_law="alos"), PLANT.depth_rating).path.fillet_radius_m == 0.0
    with pytest.raises(GuidanceConfigError, match="fillet_radius_m = 40.0 m does not fit"):
        build_guidance(dict(settings, turn_radius_m=40.0, lawnmower_spacing_m=50.0), PLANT.depth_rating)
    with pytest.raises(GuidanceConfigError, match="rounded corners .fillet_radius_m > 0."):
        curve_of(WaypointPath(((0.0, 0.0), (100.0, 0.0), (100.0, 100.0))), 0.0, 0.0)


def test_the_settings_defaults_are_the_gains_defaults():
    """The follower_* settings (scenarios, node parameters) default to FollowerGains' own defaults."""
    settings = GuidanceSettings(depth_rating_m=100.0)
    for f in dataclasses.fields(FollowerGains):
        assert getattr(settings, f"follower_{f.name}") == f.default, f.name


def test_an_autopilot_flies_the_followers_rudder_and_thrust_and_refuses_impossible_ones():
    from infante_missions.campaign import make_autopilot
    from infante_missions.scenario import load_scenario

    meas = OdometrySample(0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0)
    base = Setpoint(time=0.0, depth_m=10.0, pitch_rad=0.0, heading_rad=1.0, yaw_rate_ff_rad_s=0.0,
                    surge_speed_mps=2.0, cross_track_error_m=0.0, along_track_m=0.0, depth_profile="constant")
    given = dataclasses.replace(base, commands_rudder_and_thrust=True, rudder_rad=0.123, thrust_n=87.5)
    for controller in ("mpc", "gs"):
        autopilot = make_autopilot(controller, load_scenario("circle_depth"))
        own = autopilot.step(meas, base)
        assert own.rudder != 0.123 and abs(own.rudder) > 0.01  # a heading 1 rad off: its own loop steers
        flown = make_autopilot(controller, load_scenario("circle_depth")).step(meas, given)
        assert (flown.rudder, flown.thrust) == (0.123, 87.5)
    assert direct_horizontal(dataclasses.replace(base, rudder_rad=0.3, thrust_n=0.0), PLANT) is None  # no flag
    for change, words in ((dict(rudder_rad=math.nan), "'rudder_rad' must be a finite number"),
                          (dict(thrust_n=math.inf), "'thrust_n' must be a finite number"),
                          (dict(rudder_rad=0.6), "'rudder_rad' = 0.6 rad is outside"),
                          (dict(thrust_n=1e6), "'thrust_n' = 1000000.0 N is outside")):
        with pytest.raises(SetpointError, match=words):
            direct_horizontal(dataclasses.replace(given, **change), PLANT)


def test_the_setpoint_message_carries_the_follower_and_a_default_message_leaves_the_rudder_to_the_autopilot():
    from rclpy.serialization import deserialize_message

    from infante_msgs.msg import GuidanceSetpoint
    from infante_ros.control_messages import setpoint_encoder, setpoint_message

    assert GuidanceSetpoint().commands_rudder_and_thrust is False
    assert direct_horizontal(GuidanceSetpoint(), PLANT) is None  # zeros by default, and no flag: not flown
    numbers = dict(depth_m=10.0, pitch_rad=0.0, heading_rad=0.5, yaw_rate_ff_rad_s=0.02, surge_speed_mps=2.0,
                   cross_track_error_m=0.1, along_track_m=12.0, los_target_north_m=1.0, los_target_east_m=2.0,
                   path_leg=3)
    encoder = setpoint_encoder()
    data = setpoint_message(encoder, 5, 7, "constant", commands_rudder_and_thrust=True, rudder_rad=-0.2,
                            thrust_n=140.0, target_s_m=33.0, target_speed_mps=2.1, along_track_error_m=-0.05,
                            target_cross_track_m=0.08, **numbers)
    msg = deserialize_message(data, GuidanceSetpoint) if isinstance(data, bytes) else data
    assert msg.commands_rudder_and_thrust is True
    assert (msg.rudder_rad, msg.thrust_n, msg.target_s_m, msg.target_speed_mps, msg.along_track_error_m,
            msg.target_cross_track_m, msg.path_leg) == (-0.2, 140.0, 33.0, 2.1, -0.05, 0.08, 3)
    los = setpoint_message(encoder, 5, 7, "constant", **numbers)
    msg = deserialize_message(los, GuidanceSetpoint) if isinstance(los, bytes) else los
    assert msg.commands_rudder_and_thrust is False and math.isnan(msg.rudder_rad) and math.isnan(msg.target_s_m)


def test_a_controller_flies_the_followers_rudder_only_while_it_is_fresh(controller_node):  # noqa: F811
    """Non-lockstep, the guidance falls silent: the last rudder and thrust (0.2 rad, 120 N) are flown for
    STALE_DIRECT_S, then the setpoint's heading and speed by the controller's own loops (a rudder is open
    loop; a heading is not)."""
    from rclpy.serialization import serialize_message
    from test_faults import odometry, setpoint_msg

    from infante_control.nodes.autopilot_node import STALE_DIRECT_S

    node = controller_node

    def rudders_from(k0: int, k1: int, with_setpoint: bool) -> list[float]:
        out = []
        for k in range(k0, k1):
            t = round(0.1 * k, 6)
            if with_setpoint:
                sp = setpoint_msg(t, 10.0, 0.0, 2.0)
                sp.commands_rudder_and_thrust, sp.rudder_rad, sp.thrust_n = True, 0.2, 120.0
                node._on_setpoint(sp)
            node._on_odometry(serialize_message(odometry(t, 10.0, 0.0, 2.0, 0.0)))
            out.append(node.pub_command.messages[-1].rudder_rad)
        return out

    flown = rudders_from(0, 10, True)
    assert flown[-5:] == [0.2] * 5 and node.pub_command.messages[-1].thrust_n == 120.0
    held = rudders_from(10, 30, False)  # the last setpoint is of t = 0.9 s
    fresh = int(round(STALE_DIRECT_S / 0.1))
    assert held[:fresh] == [0.2] * fresh
    assert all(abs(r) < 0.05 for r in held[fresh + 1:]), held  # heading 0 held, on the heading: no rudder to speak of
