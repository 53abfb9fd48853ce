"""Paths users fly: waypoint legs with a circle of acceptance or rounded corners, the lawnmower, the helix;
heading loops that track a turning reference; the goals of issue 15 in short runs on the pure core."""

from __future__ import annotations

import dataclasses
import math

import pytest

from infante_control.guidance.core import (
    CirclePath,
    DepthProfile,
    Guidance,
    GuidanceConfigError,
    LineOfSight,
    SpeedProfile,
    WaypointPath,
    build_guidance,
    guidance_defaults,
    lawnmower_waypoints,
)
from infante_sim.params import load_parameters

VEHICLE_RATING_M = load_parameters().depth_rating
GUIDANCE_DEFAULTS = guidance_defaults(VEHICLE_RATING_M)


def test_cross_track_is_positive_right_of_the_leg():
    path = WaypointPath(((0.0, 0.0), (0.0, 100.0)))  # due east; right is south
    assert path.leg_geometry(0, -3.0, 40.0)[1] == pytest.approx(3.0)  # south of it: right
    assert path.leg_geometry(0, 3.0, 40.0)[1] == pytest.approx(-3.0)  # north of it: left
    guidance = Guidance(DepthProfile(), SpeedProfile(2.0), path, los=LineOfSight("los", 20.0), compensate_crab=False)
    sp = guidance.update(0.0, -3.0, 40.0)  # right of the path: steer left of east (compass < pi/2)
    assert sp.heading_rad == pytest.approx(math.pi / 2 - math.atan2(3.0, 20.0))
    assert (sp.los_target_north_m, sp.los_target_east_m) == pytest.approx((0.0, 60.0))  # lookahead along the leg


def test_legs_switch_at_the_circle_of_acceptance_and_the_last_leg_is_held():
    path = WaypointPath(((0.0, 0.0), (100.0, 0.0), (100.0, 100.0)), acceptance_radius_m=10.0)
    guidance = Guidance(DepthProfile(), SpeedProfile(2.0), path)
    assert guidance.update(0.0, 85.0, 0.0).path_leg == 0
    sp = guidance.update(0.1, 91.0, 0.0)  # within 10 m of the corner
    assert sp.path_leg == 1 and sp.along_track_m == pytest.approx(100.0 - 0.0, abs=10.0)
    assert guidance.update(0.2, 100.0, 500.0).path_leg == 1  # past the end: the last leg's line held


def test_rounded_corners_are_arcs_tangent_to_both_legs():
    path = WaypointPath(lawnmower_waypoints(0.0, 0.0, 0.0, 200.0, 100.0, 3), fillet_radius_m=50.0)
    kinds = [s[0] for s in path.segments]
    assert kinds == ["line", "arc", "arc", "line", "arc", "arc", "line"]  # 100 m spacing = two 50 m arcs
    previous_end = None
    for k in range(path.legs):
        seg = path.segments[k]
        start = seg[1:3] if seg[0] == "line" else None
        course, cross, along, length, curvature, foot = path.leg_geometry(k, *(start or path.points()[0]))
        if seg[0] == "arc":
            _, cn, ce, r, b0, sweep, cw = seg
            start = (cn + r * math.cos(b0), ce + r * math.sin(b0))
            end_bearing = b0 + (sweep if cw else -sweep)
            end = (cn + r * math.cos(end_bearing), ce + r * math.sin(end_bearing))
            assert abs(curvature) == pytest.approx(1 / 50.0) and length == pytest.approx(50.0 * math.pi / 2)
        else:
            end = seg[3:5]
        if previous_end is not None:
            assert math.dist(start, previous_end) < 1e-9, k  # continuous
        previous_end = end
    with pytest.raises(GuidanceConfigError, match="does not fit the corner"):
        WaypointPath(lawnmower_waypoints(0.0, 0.0, 0.0, 200.0, 40.0, 3), fillet_radius_m=50.0)


@pytest.mark.parametrize("change, text", [
    ({"path": "waypoints", "waypoints": [0.0, 0.0, 100.0]}, "pairs"),
    ({"path": "waypoints", "waypoints": [0.0, 0.0, 0.5, 0.0]}, "within 1 m"),
    ({"path": "waypoints", "waypoints": [0.0, 0.0]}, "at least two"),
    ({"path": "lawnmower", "lawnmower_legs": 0}, "lawnmower_legs"),
    ({"path": "lawnmower", "lawnmower_spacing_m": 1.0}, "lawnmower_spacing_m"),
    ({"path": "spiral"}, "'spiral'"),
    ({"path": "helix", "depth_final_m": 900.0}, "depth_final_m"),
    ({"path": "circle", "turn_radius_m": 1.0}, "turn_radius_m"),
])
def test_bad_path_settings_are_refused_naming_the_value(change, text):
    with pytest.raises(GuidanceConfigError, match=text):
        build_guidance(dict(GUIDANCE_DEFAULTS) | change, VEHICLE_RATING_M)


def test_the_helix_descends_its_depth_per_lap_and_stops_at_the_final_depth():
    values = dict(GUIDANCE_DEFAULTS, path="helix", depth_m=10.0, depth_final_m=25.0, helix_depth_per_lap_m=10.0)
    guidance = build_guidance(values)
    guidance.along_track_m = 2 * math.pi * 100.0 * 0.5
    assert guidance.helix_depth() == pytest.approx(15.0)
    guidance.along_track_m = 2 * math.pi * 100.0 * 3
    assert guidance.helix_depth() == pytest.approx(25.0)
    points = guidance.path_points()
    assert points[0][2] == pytest.approx(10.0) and points[-1][2] == pytest.approx(25.0)
    assert all(b[2] >= a[2] for a, b in zip(points, points[1:]))


# ----------------------------------------------------------------------------- closed loop
def _run(scenario_name: str, controller: str, duration_s: float, **guidance):
    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario

    base = load_scenario(scenario_name)
    return run_scenario_core(dataclasses.replace(base, duration_s=duration_s,
                                                 guidance=dict(base.guidance, **guidance)), controller)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_the_heading_loops_track_a_turning_reference(controller):
    """Plain LOS with the crab compensated leaves on the 100 m circle only what the heading loop lags:
    measured 0.0002 m (MPC, its terminal target on the turn's steady motion; 0.375 m with the steady
    target) and 0.0000 m (GS, the steady-turn rudder fed forward)."""
    m = _run("circle_depth", controller, 400.0, guidance_law="los", depth_profile="constant")["metrics"]
    assert m["cross_track_rms_steady_m"] <= 0.02, m["cross_track_rms_steady_m"]


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_the_lawnmower_holds_its_legs_and_its_turns(controller):
    """Two legs of the lawnmower scenario (rounded 50 m corners, LOS): cross-track on the straight legs
    after their first 30 s measured 0.014 m (MPC) / 0.040 m (GS) (goal 0.1), turn overshoot 0.5 m (goal 5)."""
    m = _run("lawnmower", controller, 260.0, lawnmower_legs=2)["metrics"]
    assert m["legs_flown"] >= 3
    assert m["cross_track_max_legs_m"] <= 0.1, m["cross_track_max_legs_m"]
    assert m["turn_overshoot_max_m"] <= 5.0, m["turn_overshoot_max_m"]


def test_a_rate_limited_turn_feeds_its_rate_forward():
    """A 90-degree corner with the acceptance circle: the heading setpoint turns at U / turn_radius_m with
    that yaw-rate feed-forward, not in one step."""
    path = WaypointPath(((0.0, 0.0), (100.0, 0.0), (100.0, 100.0)), acceptance_radius_m=10.0)
    guidance = Guidance(DepthProfile(), SpeedProfile(2.0), path, turn_radius_m=40.0)
    guidance.update(0.0, 80.0, 0.0)
    sp = guidance.update(0.1, 95.0, 0.0)  # the next leg: east
    assert sp.path_leg == 1
    assert sp.heading_rad == pytest.approx(2.0 / 40.0 * 0.1) and sp.yaw_rate_ff_rad_s == pytest.approx(0.05)
    free = Guidance(DepthProfile(), SpeedProfile(2.0), CirclePath(0.0, 100.0, 100.0, True, 20.0))
    assert free.update(0.0, 0.0, 0.0).yaw_rate_ff_rad_s == pytest.approx(0.02)  # on the circle: U / R


def test_the_steady_turn_rudder_matches_the_plants_turn():
    """The gain schedule's rudder feed-forward per yaw rate, from the linear model, against the nonlinear
    plant's steady turn at 0.1 rad of rudder and 2 m/s: the same sign and within 15 %."""
    from infante_control.scheduled.autopilot import steady_turn_rudder_per_yaw_rate
    from infante_sim.linearize import trim, trimmed_state
    from infante_sim.params import load_parameters
    from infante_sim.simulator import Simulator

    params = load_parameters()
    sim = Simulator(params, dt=0.05, initial_state=trimmed_state(params, 2.0, 10.0))
    command = list(trim(params, 2.0).command)
    command[2] = 0.1
    sim.apply_command(command)
    for _ in range(4000):
        sim.step()
    yaw_rate = sim.state[11]
    (per_rate,) = steady_turn_rudder_per_yaw_rate(params, (2.0,))
    assert per_rate * yaw_rate == pytest.approx(0.1, rel=0.15)


@pytest.mark.slow
def test_the_rudder_feed_forward_shortens_the_turns_transient():
    """Two lawnmower legs with the gain schedule: the overshoot after the turns measured 0.446 m with the
    steady-turn rudder fed forward, 0.488 m without it (the integrator has to build it)."""
    from infante_missions import campaign
    from infante_missions.scenario import load_scenario

    base = load_scenario("lawnmower")
    scenario = dataclasses.replace(base, duration_s=260.0, guidance=dict(base.guidance, lawnmower_legs=2))
    with_ff = campaign.run_scenario_core(scenario, "gs")["metrics"]["turn_overshoot_max_m"]
    original = campaign.make_autopilot

    def without_ff(controller, s):
        autopilot = original(controller, s)
        autopilot._rudder_per_yaw_rate = autopilot._rudder_per_yaw_rate * 0.0
        return autopilot

    campaign.make_autopilot = without_ff
    try:
        without = campaign.run_scenario_core(scenario, "gs")["metrics"]["turn_overshoot_max_m"]
    finally:
        campaign.make_autopilot = original
    assert with_ff < 0.95 * without, (with_ff, without)


def test_new_parameters_carry_the_progress_along_the_same_path():
    """A lookahead or law change keeps the leg and the along-track distance; a new path starts over; the
    adapted state carries over only for the same law."""
    values = dict(GUIDANCE_DEFAULTS, path="lawnmower", guidance_law="alos")
    flown = build_guidance(values)
    for k in range(60):
        flown.update(0.1 * k, 4.0 * k, 2.0)  # up the first leg, 2 m to its right
    flown.leg, flown.los.crab_rad = 1, 0.05
    retuned = build_guidance(dict(values, lookahead_m=30.0))
    retuned.carry_over(flown)
    assert (retuned.leg, retuned.along_track_m, retuned.los.crab_rad) == (1, flown.along_track_m, 0.05)
    other_law = build_guidance(dict(values, guidance_law="ilos"))
    other_law.carry_over(flown)
    assert other_law.leg == 1 and other_law.los.crab_rad == 0.0
    moved = build_guidance(dict(values, lawnmower_spacing_m=120.0))
    moved.carry_over(flown)
    assert (moved.leg, moved.along_track_m) == (0, 0.0)


def test_guidance_settings_are_typed_and_checked_at_construction():
    """GuidanceSettings: a float takes an int but never a bool, an int no float, the lists become tuples of
    floats; an unknown setting and a missing depth rating are named; the settings are frozen."""
    from infante_control.guidance.settings import FIELDS, GuidanceSettings

    s = GuidanceSettings(depth_rating_m=300, lookahead_m=25, waypoints=[0, 0, 100, 5])
    assert s.lookahead_m == 25.0 and isinstance(s.lookahead_m, float) and s.depth_rating_m == 300.0
    assert s.waypoints == (0.0, 0.0, 100.0, 5.0)
    assert GuidanceSettings.from_mapping(s.as_dict()) == s and set(s.as_dict()) == set(FIELDS)
    assert s.as_dict()["waypoints"] == [0.0, 0.0, 100.0, 5.0]  # a list, as a ROS parameter or YAML holds it
    for change, needle in (({"lookahead_m": True}, "lookahead_m must be a float, got True"),
                           ({"lawnmower_legs": 4.0}, "lawnmower_legs must be a int, got 4.0"),
                           ({"circle_clockwise": 1}, "circle_clockwise must be a bool, got 1"),
                           ({"path": 3}, "path must be a str, got 3"),
                           ({"depth_steps": [0.0, "ten"]}, "depth_steps must be a list of numbers"),
                           ({"speed_mps": "2"}, "speed_mps must be a float, got '2'")):
        with pytest.raises(GuidanceConfigError, match=needle):
            s.replace(**change)
    with pytest.raises(GuidanceConfigError, match=r"unknown guidance setting\(s\) \['lookahed_m'\]"):
        GuidanceSettings.from_mapping({"lookahed_m": 20.0}, depth_rating_m=500.0)
    with pytest.raises(GuidanceConfigError, match="depth_rating_m is not given"):
        GuidanceSettings.from_mapping({"lookahead_m": 20.0})
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.lookahead_m = 1.0
    # the vehicle's rating bounds the settings' own
    with pytest.raises(GuidanceConfigError, match="depth_rating_m = 600.0 m exceeds the vehicle's depth rating 500 m"):
        build_guidance(GuidanceSettings(depth_rating_m=600.0), 500.0)
    assert build_guidance(GuidanceSettings(depth_rating_m=400.0), 500.0).depth.depth_rating_m == 400.0


def test_the_guidance_core_reads_no_plant_file_and_needs_no_plant_package():
    """Plant data is passed in (the vehicle's depth rating), never read at import: importing the guidance
    core, and the scenario module that uses it, loads neither the plant's parameter file nor infante_sim."""
    import subprocess
    import sys

    code = ("import sys\n"
            "import infante_control.guidance.core, infante_control.guidance.settings\n"
            "assert not [m for m in sys.modules if m.startswith('infante_sim')], sorted(sys.modules)\n"
            "import infante_sim.params as p\n"
            "p.load_parameters = lambda *a, **k: (_ for _ in ()).throw(RuntimeError('plant file read at import'))\n"
            "import infante_control.nodes.guidance_node, infante_missions.scenario\n"
            "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
