"""Guidance: circle LOS geometry, depth and speed profiles, validation, and the node."""

from __future__ import annotations

import math

import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from infante_control.guidance.core import (
    MIN_CIRCLE_RADIUS_M,
    CirclePath,
    DepthProfile,
    Guidance,
    GuidanceConfigError,
    SpeedProfile,
)
from infante_control.nodes.guidance_node import GuidanceNode
from infante_sim.linearize import trimmed_state
from infante_sim.model import IX, InfanteModel
from infante_sim.params import load_parameters


def test_clockwise_circle_geometry_and_los():
    path = CirclePath(0.0, 0.0, 100.0, clockwise=True, lookahead_m=20.0)
    # on the circle, due north of the centre, travelling clockwise: heading east
    chi, e, _ = path.geometry(100.0, 0.0)
    assert chi == pytest.approx(math.pi / 2) and e == pytest.approx(0.0)
    # outside the circle (left of the path when going clockwise): steer right, towards the centre
    heading, e = path.los_heading(110.0, 0.0)
    assert e == pytest.approx(-10.0)
    assert heading == pytest.approx(math.pi / 2 + math.atan(10 / 20))
    # inside (right of the path): steer left
    heading, e = path.los_heading(90.0, 0.0)
    assert e == pytest.approx(10.0) and heading < math.pi / 2


def test_counter_clockwise_circle():
    path = CirclePath(0.0, 0.0, 100.0, clockwise=False)
    chi, e, _ = path.geometry(100.0, 0.0)
    assert chi == pytest.approx(-math.pi / 2)
    _, e = path.los_heading(110.0, 0.0)
    assert e == pytest.approx(10.0)  # outside is right of a counter-clockwise path


def test_along_track_accumulates_arc_length():
    g = Guidance(DepthProfile(), SpeedProfile(), CirclePath(0.0, 0.0, 100.0))
    for k in range(91):
        a = math.radians(k)
        sp = g.update(k, 100 * math.cos(a), 100 * math.sin(a))
    assert sp.along_track_m == pytest.approx(100 * math.pi / 2, rel=1e-6)
    assert sp.yaw_rate_ff_rad_s == pytest.approx(2.0 / 100.0)


def test_depth_profiles():
    pulse = DepthProfile("pulse", depth_m=10.0, amplitude_m=8.0, start_s=10.0, period_s=100.0)
    assert [pulse(t) for t in (0, 9.99, 10, 59.9, 60, 109.9, 110)] == [10, 10, 18, 18, 10, 10, 18]
    ramp = DepthProfile("ramp", depth_m=10.0, final_m=20.0, start_s=5.0, rate_mps=0.5)
    assert [ramp(t) for t in (0, 5, 15, 25, 100)] == [10, 10, 15, 20, 20]
    up = DepthProfile("ramp", depth_m=20.0, final_m=10.0, start_s=0.0, rate_mps=1.0)
    assert up(5.0) == 15.0
    steps = DepthProfile("steps", depth_m=5.0, steps=((10.0, 15.0), (50.0, 25.0)))
    assert [steps(t) for t in (0, 10, 49, 50)] == [5, 15, 15, 25]
    assert DepthProfile("step", depth_m=0.0, final_m=200.0, start_s=10.0)(10.0) == 200.0


def test_speed_ramp():
    s = SpeedProfile(1.0, 2.5, 10.0, 40.0)
    assert [s(t) for t in (0, 10, 25, 40, 100)] == [1.0, 1.0, 1.75, 2.5, 2.5]


@pytest.mark.parametrize("make, text", [
    (lambda: DepthProfile("constant", depth_m=-1.0), "depth_m = -1.0 m is outside [0.0, 500.0]"),
    (lambda: DepthProfile("step", depth_m=10.0, final_m=900.0), "depth_final_m = 900.0"),
    (lambda: DepthProfile("pulse", depth_m=495.0, amplitude_m=8.0), "depth_m + pulse_amplitude_m"),
    (lambda: DepthProfile("wobble"), "depth_profile = 'wobble'"),
    (lambda: DepthProfile("steps", steps=((10.0, 5.0), (5.0, 6.0))), "must increase"),
    (lambda: SpeedProfile(0.2), "speed_mps = 0.2 m/s is outside [1.0, 2.5]"),
    (lambda: CirclePath(radius_m=10.0), f"circle_radius_m = 10.0 m is outside [{MIN_CIRCLE_RADIUS_M}"),
    (lambda: CirclePath(radius_m=math.nan), "circle_radius_m = nan"),
])
def test_out_of_range_settings_are_refused_naming_value_and_bound(make, text):
    with pytest.raises(GuidanceConfigError, match=text.replace("[", r"\[").replace("+", r"\+")):
        make()


def test_min_radius_is_above_the_plants_full_rudder_turn():
    params = load_parameters()
    model = InfanteModel(params)
    x = trimmed_state(model.params, 2.0, depth=20.0)
    command = [0.0, 0.0, params.fin_limit, x[IX["thrust"]]]
    for _ in range(int(200 / 0.02)):
        x = model.step(x, command, 0.02)
    ground_speed = math.hypot(x[IX["u"]], x[IX["v"]])
    radius = ground_speed / abs(x[IX["r"]])
    assert radius < MIN_CIRCLE_RADIUS_M


def test_node_refuses_bad_parameters_at_construction_and_at_set_time(ros):
    with pytest.raises(GuidanceConfigError, match="circle_radius_m = 5.0"):
        GuidanceNode(context=ros.context, parameter_overrides=[Parameter("circle_radius_m", value=5.0)])
    locked = ros.add(GuidanceNode(context=ros.context))  # nothing live by default: a running stack is read-only
    refused = locked.set_parameters([Parameter("depth_m", value=60.0)])[0]
    assert not refused.successful and locked.core.depth(0.0) != 60.0
    with pytest.raises(ValueError, match=r"'live_parameters': \['period_s'\] cannot be live"):
        GuidanceNode(context=ros.context, parameter_overrides=[Parameter("live_parameters", value="period_s")])
    node = ros.add(GuidanceNode(context=ros.context, parameter_overrides=[
        Parameter("live_parameters", value="depth_m")]))
    result = node.set_parameters([Parameter("depth_m", value=-3.0)])[0]
    assert not result.successful and "depth_m = -3.0 m" in result.reason
    assert node.set_parameters([Parameter("depth_m", value=30.0)])[0].successful
    assert node.core.depth(0.0) == 30.0


def test_setpoint_and_path_are_in_the_odometry_frame(ros):
    """One world frame for everything the stack publishes about the world: odom (REP 105)."""
    from infante_core.frames import WORLD_FRAME

    node = ros.add(GuidanceNode(context=ros.context))
    captured = []
    node.pub_setpoint = type("Capture", (), {"publish": lambda self, m: captured.append(m)})()
    from infante_core.samples import OdometrySample

    from infante_ros.conversions import odometry_to_ros

    node._on_odometry(serialize_message(odometry_to_ros(OdometrySample(0.0, 0, 0, 10.0, 0, 0, 0, 2.0, 0, 0, 0, 0, 0))))
    from rclpy.serialization import deserialize_message

    from infante_msgs.msg import GuidanceSetpoint

    # published pre-serialized (infante_ros.control_messages): what a subscriber gets
    setpoints = [deserialize_message(m, GuidanceSetpoint) if isinstance(m, bytes) else m for m in captured]
    assert WORLD_FRAME == "odom" and [m.header.frame_id for m in setpoints] == ["odom"]


def test_a_long_circle_on_the_pure_core_runs_past_the_first_laps():
    """400 s on the 100 m circle: the yaw passes 7 rad (a lap and more); the pure core wraps it as
    the odometry's quaternion does, so the autopilot never refuses it."""
    from infante_control.mpc.autopilot import MpcAutopilot, load_preset
    from infante_missions.closed_loop import run
    from infante_sim.simulator import Simulator

    params = load_parameters()
    sim = Simulator(params, dt=0.01, initial_depth=10.0)
    guidance = Guidance(DepthProfile(), SpeedProfile(2.0), CirclePath(0.0, 100.0, 100.0, True, lookahead_m=20.0))
    out = run(sim, MpcAutopilot(params, load_preset("tuned")), guidance, 400.0)
    assert abs(sim.state[5]) > 7.0 and out["metrics"]["fallback_steps"] == 0
    assert max(abs(z - 10.0) for z in out["odometry"]["z"][-1000:]) < 0.05


# ---------------------------------------------------------------- path-following laws
def _circle_run(controller: str, law: str, duration_s: float, current=(0.0, 0.0, 0.0), crab: bool = True) -> dict:
    from infante_control.guidance.core import CirclePath, DepthProfile, Guidance, LineOfSight, SpeedProfile
    from infante_control.mpc.autopilot import MpcAutopilot, load_preset
    from infante_control.scheduled.autopilot import GsAutopilot
    from infante_missions.closed_loop import run
    from infante_sim.params import load_parameters
    from infante_sim.simulator import CurrentConfig, Simulator

    params = load_parameters()
    path = CirclePath(0.0, 100.0, 100.0, True, 20.0)
    guidance = Guidance(DepthProfile("constant", depth_m=10.0), SpeedProfile(2.0, 2.0), path, 0.0,
                        LineOfSight(law, 20.0), compensate_crab=crab)
    autopilot = GsAutopilot(params) if controller == "gs" else MpcAutopilot(params, load_preset("tuned"))
    sim = Simulator(params, dt=0.01, initial_depth=10.0, current=CurrentConfig(current))
    return run(sim, autopilot, guidance, duration_s)["metrics"]


@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_the_default_law_holds_the_circle_to_centimetres(controller):
    """ALOS with the crab compensated, 100 m circle at 2 m/s: steady cross-track RMS after the first lap
    measured 0.0000 m for both (goal 0.05). Plain LOS on heading, as before: 0.756 m (MPC: sideslip
    plus its heading lag) and 0.386 m (GS: sideslip), as the issue measured."""
    default = _circle_run(controller, "alos", 500.0)
    assert default["cross_track_rms_steady_m"] <= 0.05
    plain = _circle_run(controller, "los", 500.0, crab=False)
    assert plain["cross_track_rms_steady_m"] >= 0.3  # the check sees the error it is meant to catch


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_circle_current_holds_the_path_to_a_decimetre(controller):
    """0.3 m/s current towards the east (the circle_current scenario): steady cross-track RMS measured
    0.028 m (GS) and 0.044 m (MPC) with the default gain 0.05 (goal 0.10; 0.065 / 0.103 with 0.02). The
    crab needed turns with the vehicle around the circle: ALOS alone (no measured crab) left about 1.1 m,
    plain LOS 2.0-2.2 m (measured with a northward current)."""
    m = _circle_run(controller, "alos", 800.0, current=(0.0, 0.3, 0.0))
    assert m["cross_track_rms_steady_m"] <= 0.10, m["cross_track_rms_steady_m"]


def test_alos_adapts_towards_the_path_and_stays_bounded():
    """Vehicle right of the path (e > 0): beta_hat grows, the heading turns further left (compass: smaller),
    and the correction never exceeds its bound; ILOS likewise; an unknown law is named."""
    from infante_control.guidance.core import GuidanceConfigError, LineOfSight

    alos = LineOfSight("alos", 20.0, alos_gain=0.5, max_correction_rad=0.2)
    first = alos.heading(1.0, 2.0, 2.0, 0.1)
    for _ in range(1000):
        last = alos.heading(1.0, 2.0, 2.0, 0.1)
    assert last < first and alos.crab_rad == pytest.approx(0.2)
    ilos = LineOfSight("ilos", 20.0, ilos_sigma=0.5, max_correction_rad=0.2)
    for _ in range(100000):
        ilos.heading(1.0, 2.0, 2.0, 0.1)
    assert 0 < ilos.correction_rad <= 0.2 + 1e-9
    with pytest.raises(GuidanceConfigError, match="'pid'"):
        LineOfSight("pid")
