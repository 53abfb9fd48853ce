"""Integrity: nothing on the domain steers the vehicle but its own stack, and a lost vehicle fails the run.

Each test is an attack the stack once lost to (issue 23): measured fins at 1e6 rad, plausible
fake fins, a second publisher on a topic the stack owns, a parameter call, the reset service,
a second stack on the domain, a far-future stamp in a bag, a frozen controller. Nodes are
driven by calling their callbacks (no wall-clock rates); the graph checks wait on conditions.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import claim_args
from infante_core.samples import ActuatorSample, WaterVelocitySample
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from test_faults import Capture, assert_commands_safe, odometry, setpoint_msg

from infante_control.common.autopilot import Command, actuator_implausibility, clamp_command
from infante_msgs.msg import ActuatorCommand
from infante_ros import topics
from infante_ros.conversions import command_to_ros, water_velocity_to_ros
from infante_ros.qos import qos_from_spec
from infante_sim.params import load_parameters

REPO = Path(__file__).resolve().parent.parent
PARAMS = load_parameters()
LIMIT = PARAMS.fin_limit


def _controller(ros, kind: str):
    if kind == "mpc":
        from infante_control.nodes.mpc_node import MpcNode as cls
    else:
        from infante_control.nodes.gs_node import GsNode as cls
    node = ros.add(cls(context=ros.context, parameter_overrides=[Parameter("wait_for_setpoint", value=False)]))
    node.pub_command, node.pub_status = Capture(node.pub_command), Capture(node.pub_status)
    return node


def _fins(t: float, bow: float, stern: float = 0.0, rudder: float = 0.0, thrust: float = 141.6,
          source: str = "sim_actual") -> ActuatorCommand:
    return command_to_ros(ActuatorSample(t, bow, stern, rudder, thrust, source))


def _fly(node, steps: int, fins=None, t0: float = 0.0, depth: float = 10.0) -> None:
    """``steps`` control instants at 0.1 s: setpoint 14 m (a dive: the fins work), odometry, fins."""
    for k in range(steps):
        t = round(t0 + 0.1 * k, 6)
        node._on_setpoint(setpoint_msg(t, 14.0, 0.0, 2.0))
        if fins is not None:
            node._on_actuators(serialize_message(fins(t)))
        node._on_odometry(serialize_message(odometry(t, depth, 0.0, 2.0, 0.0)))


# ------------------------------------------------------------------ measured fins are data, not truth
@pytest.mark.parametrize("kind", ["mpc", "gs"])
def test_measured_fins_at_a_million_radians_are_refused_and_never_reach_a_fin(ros, kind):
    node = _controller(ros, kind)
    node._now = lambda: 1e9  # every stamp is in the past: the stamp gate is not what is tested here
    _fly(node, 5)
    before = node.rejected_inputs
    _fly(node, 20, fins=lambda t: _fins(t, 1e6, -1e6), t0=0.5)
    assert node.rejected_inputs - before >= 20  # each one refused and counted
    assert node.actuators is None or abs(node.actuators.bow) <= LIMIT
    assert_commands_safe(node.pub_command.messages)
    assert all(m.source == node.autopilot.name for m in node.pub_command.messages)  # never "safe" for it


def test_fake_fins_that_jump_faster_than_the_rate_limit_are_refused():
    before = ActuatorSample(1.0, 0.0, 0.0, 0.0, 141.6)
    jump = ActuatorSample(1.01, 0.3, -0.3, 0.0, 141.6)
    assert "bow moved 0.3 rad" in actuator_implausibility(jump, before, PARAMS)
    reach = PARAMS.fin_rate_limit * 0.01
    assert actuator_implausibility(ActuatorSample(1.01, 0.99 * reach, 0.0, 0.0, 141.6), before, PARAMS) == ""
    assert "thrust" in actuator_implausibility(ActuatorSample(1.0, 0.0, 0.0, 0.0, 1e9), None, PARAMS)
    assert "stern deflection" in actuator_implausibility(ActuatorSample(1.0, 0.0, LIMIT + 1e-3, 0.0, 0.0), None,
                                                         PARAMS)


@pytest.mark.parametrize("kind", ["mpc", "gs"])
def test_every_published_command_is_clamped_whatever_the_core_returns(ros, kind):
    """The shell's last guard: a core that returns -999 999.9 rad publishes the fin limit."""
    node = _controller(ros, kind)
    node._now = lambda: 1e9
    node.autopilot.step = lambda meas, sp, fins: Command(-999_999.9, 2.0, -1e308, 1e9)
    _fly(node, 3)
    sent = node.pub_command.messages
    assert sent and [(m.bow_plane_rad, m.stern_plane_rad, m.rudder_rad, m.thrust_n) for m in sent][-1] == (
        -LIMIT, LIMIT, -LIMIT, PARAMS.thrust_max)
    c = clamp_command(Command(0.1, -0.2, 0.3, 100.0), PARAMS)
    assert (c.bow, c.stern, c.rudder, c.thrust) == (0.1, -0.2, 0.3, 100.0)


def _vertical_mpc():
    from infante_control.mpc.autopilot import MpcAutopilot, load_preset

    return MpcAutopilot(PARAMS, load_preset("tuned"), 2.0).vertical


def test_mpc_core_clamps_an_applied_input_beyond_its_limits():
    """One measured input at 1e6 rad: the plan and the estimate stay sane (the entry clamp)."""
    mpc = _vertical_mpc()
    y, ref = np.array([10.0, 0.0, 0.0]), np.array([14.0, 0.0, 0.0])
    for _ in range(5):
        mpc.step(y, ref)
    result = mpc.step(y, ref, u_applied=np.array([1e6, -1e6]))
    lo, hi = mpc.model.u_min, mpc.model.u_max
    assert np.all(result.u >= lo - 1e-12) and np.all(result.u <= hi + 1e-12)
    assert np.all(np.abs(mpc.x_hat) < 1e3), mpc.x_hat  # an unclamped 1e6 shifts the estimate by Ba * 1e6
    for _ in range(10):
        r = mpc.step(y, ref)
        assert np.all(r.u >= lo - 1e-12) and np.all(r.u <= hi + 1e-12)


def test_mpc_core_holds_within_its_box_on_every_fallback_path(monkeypatch):
    """The shifted plan, the hold and the cold start's held input never leave [u_min, u_max]."""
    from infante_control.mpc.linear_mpc import MpcResult, clamp_input

    mpc = _vertical_mpc()
    y, ref = np.array([10.0, 0.0, 0.0]), np.array([14.0, 0.0, 0.0])
    mpc.step(y, ref)
    lo, hi = mpc.model.u_min, mpc.model.u_max
    mpc.u_prev = np.array([-1e6, 1e6])  # what an unclamped measured fin once left there
    unsolved = MpcResult(u=mpc.u_prev.copy(), status="maximum iterations reached", solved=False, iterations=0,
                         solve_time_us=0.0, max_slack=math.nan, active_constraints=0, fallback="hold")
    monkeypatch.setattr(mpc, "_solve_step", lambda *a: unsolved)
    held = mpc.step(y, ref)
    assert held.fallback == "reinitialized" and np.all(held.u >= lo) and np.all(held.u <= hi), held.u
    du = mpc.model.du_max
    far = np.array([-1e6, 1e6])
    assert clamp_input(far, far, lo, hi, du).tolist() == [lo[0], hi[1]]
    assert clamp_input(np.array([0.5, 0.5]), np.zeros(2), lo, hi, du).tolist() == [min(hi[0], du[0]),
                                                                                    min(hi[1], du[1])]


# ------------------------------------------------------------------ a second publisher of the measured fins
def test_a_second_actuator_state_publisher_makes_the_controller_distrust_the_fins(ros):
    node = _controller(ros, "mpc")
    real = ros.add(Node("infante_sim", context=ros.context))
    real.create_publisher(ActuatorCommand, topics.ACTUATOR_STATE.name, qos_from_spec(topics.ACTUATOR_STATE))
    node._check_fin_publishers()
    foe = ros.add(Node("foe", context=ros.context))
    foe.create_publisher(ActuatorCommand, topics.ACTUATOR_STATE.name, qos_from_spec(topics.ACTUATOR_STATE))

    def distrusted():
        node._check_fin_publishers()
        return not node.fins_trusted

    assert ros.spin_until(distrusted, 30)
    seen = []
    node.autopilot.step = lambda meas, sp, fins: seen.append(fins) or Command(0.0, 0.0, 0.0, 141.6)
    node._now = lambda: 1e9
    _fly(node, 3, fins=lambda t: _fins(t, 0.0))
    assert seen and all(f is None for f in seen)  # flying on its own commands


# ------------------------------------------------------------------ fresh data
@pytest.mark.parametrize("kind", ["mpc", "gs"])
def test_sensor_subscriptions_keep_only_the_newest_sample(ros, kind):
    node = _controller(ros, kind)
    depths = {s.topic_name: s.qos_profile.depth for s in node.subscriptions}
    for topic in (topics.ODOMETRY, topics.DEPTH, topics.ACTUATOR_STATE, topics.WATER_VELOCITY):
        assert depths[topic.name] == 1, topic.name


@pytest.mark.parametrize("kind", ["mpc", "gs"])
def test_a_controller_that_missed_the_instants_sample_still_steps_on_the_next(ros, kind):
    """Paced, newest sample only: the odometry of t = 0.1 s was overwritten by 0.11 s before it was taken.
    The guidance stamped its setpoint 0.1 s and the speed log read at 0.1 s: the step for the instant
    0.1 goes ahead on the 0.11 s sample (it once waited for a setpoint of 0.11 s that never comes)."""
    from infante_control.nodes.gs_node import GsNode
    from infante_control.nodes.mpc_node import MpcNode
    from infante_msgs.msg import DepthStamped
    from infante_ros.conversions import time_to_ros

    cls = MpcNode if kind == "mpc" else GsNode
    node = ros.add(cls(context=ros.context, parameter_overrides=[Parameter("wait_for_setpoint", value=True)]))
    node.pub_command, node.pub_status = Capture(node.pub_command), Capture(node.pub_status)
    node._now = lambda: 10.0

    def sensors(t_odom: float, t_instant: float) -> None:
        node._on_water(serialize_message(water_velocity_to_ros(WaterVelocitySample(t_instant, 2.0, 0.0, 0.0))))
        node._on_setpoint(setpoint_msg(t_instant, 10.0, 0.0, 2.0))
        depth = DepthStamped(depth_m=10.0)
        depth.header.stamp = time_to_ros(t_odom)
        node._on_depth(serialize_message(depth))
        node._on_actuators(serialize_message(_fins(t_odom, 0.0)))
        node._on_odometry(serialize_message(odometry(t_odom, 10.0, 0.0, 2.0, 0.0)))

    sensors(0.0, 0.0)
    sensors(0.11, 0.1)
    sensors(0.21, 0.2)
    stamps = [round(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, 6) for m in node.pub_command.messages]
    assert stamps == [0.0, 0.11, 0.21], stamps


def test_a_step_on_a_stale_sample_is_counted_and_reported(ros):
    node = _controller(ros, "gs")
    clock = {"lag": 0.0}
    node._now = lambda: node.last_odometry_time + clock["lag"] if node.last_odometry_time is not None else 0.0
    _fly(node, 3)
    assert node.late_steps == 0
    clock["lag"] = 0.55
    _fly(node, 2, t0=0.3)
    assert node.late_steps == 2
    last = node.pub_status.messages[-1]
    assert last.late_steps == 2 and abs(last.input_age_s - 0.55) < 1e-6


def test_odometry_out_of_order_is_counted_not_silently_dropped(ros):
    node = _controller(ros, "gs")
    node._now = lambda: 10.0
    node._on_setpoint(setpoint_msg(0.0, 10.0, 0.0, 2.0))
    # stamped ahead of the real stream (within the lead)
    node._on_odometry(serialize_message(odometry(1.2, 10.0, 0.0, 2.0, 0.0)))
    before = node.rejected_inputs
    for k in range(5):
        node._on_odometry(serialize_message(odometry(1.0 + 0.01 * k, 10.0, 0.0, 2.0, 0.0)))
    assert node.rejected_inputs - before == 5


def test_refusals_are_rate_limited_per_node_even_when_two_inputs_alternate(ros):
    node = _controller(ros, "mpc")
    lines = []
    node._refusal_log._warn = lines.append
    node._now = lambda: 1e9
    start = time.monotonic()
    for k in range(200):
        t = 0.01 * k
        node._on_actuators(serialize_message(_fins(t, 1e6)))  # refused: beyond the limit
        node._on_water(serialize_message(water_velocity_to_ros(WaterVelocitySample(t, 40.0, 0.0, 0.0))))  # 40 m/s
    elapsed = time.monotonic() - start
    bucket = node._refusal_log.bucket
    assert node.rejected_inputs >= 400
    assert len(lines) <= bucket.burst + math.ceil(elapsed * bucket.rate_per_s) + 1, len(lines)


# ------------------------------------------------------------------ the run's verdict: the envelope
def test_a_run_that_leaves_its_envelope_fails(tmp_path, domain_id):
    """The MPC pulse pitches to 0.175 rad: with the bound at 0.1 rad the run is lost, named, not completed."""
    import dataclasses

    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    scenario = dataclasses.replace(load_scenario("seed_mpc_pulse"), duration_s=30.0)
    result = run_in_process(scenario, "mpc", tmp_path / "bag", domain_id=domain_id,
                            sim_overrides={"envelope_max_pitch_rad": 0.1})
    assert not result.completed and result.lost.startswith("pitch ") and result.stop_reason == result.lost
    assert result.sim_time_s < 30.0
    assert (tmp_path / "bag" / "metadata.yaml").is_file()  # the bag is finished all the same


def test_a_silent_controller_loses_the_run(ros):
    """No command applied for 3 s of sim time (a frozen controller node): lost, whatever the vehicle does."""
    from infante_sim.sim_node import SimNode

    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[
        Parameter("initial_depth_m", value=10.0), Parameter("command_period_s", value=0.0),
        Parameter("duration_s", value=20.0), Parameter("command_timeout_s", value=0.0),
        Parameter("wait_for_first_command", value=False)]))  # (a controller that never answered: see below)
    assert ros.spin_until(lambda: sim.finished, 120)
    # at the first step past the 3 s bound, though the simulator takes 2 s of steps in one compiled call:
    # it goes back to the step that left the envelope (SimNode._step_burst), and the run ends there
    assert sim.lost.startswith("controller silent") and "at t = 3.01 s" in sim.lost, sim.lost
    assert sim.sim.time == pytest.approx(3.01, abs=1e-9) and sim.sim.steps == 301, (sim.sim.time, sim.sim.steps)


# ------------------------------------------------------------------ guarded control channels
def test_reset_exists_only_when_asked_for_and_never_moves_time_back(ros):
    from infante_msgs.srv import ResetSimulation
    from infante_sim.sim_node import SimNode

    closed = ros.add(SimNode(context=ros.context))
    assert "/infante/reset" not in [s.srv_name for s in closed.services]
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[Parameter("allow_reset", value=True),
                                                                    Parameter("initial_depth_m", value=10.0)]))
    assert "/infante/reset" in [s.srv_name for s in sim.services]
    for _ in range(50):
        sim.sim.step()
    t = sim.sim.time
    response = sim._on_reset(ResetSimulation.Request(depth_m=30.0, surge_speed_mps=2.0), ResetSimulation.Response())
    assert response.success and sim.sim.time == t and abs(sim.sim.depth - 30.0) < 1e-9


def test_a_foreign_setpoint_publisher_stops_the_run_and_is_named(ros):
    from infante_msgs.msg import GuidanceSetpoint
    from infante_sim.sim_node import SimNode

    sim = ros.add(SimNode(context=ros.context))
    ros.add(Node("infante_guidance", context=ros.context)).create_publisher(
        GuidanceSetpoint, topics.SETPOINT.name, qos_from_spec(topics.SETPOINT))
    foe = ros.add(Node("foe", context=ros.context))
    foe.create_publisher(GuidanceSetpoint, topics.SETPOINT.name, qos_from_spec(topics.SETPOINT))
    assert ros.spin_until(lambda: bool(sim.interference), 30)
    assert "/infante/setpoint" in sim.interference and "/foe" in sim.interference and sim.finished


def test_a_second_stack_refuses_to_start_on_a_taken_domain_and_the_first_goes_on(ros, tmp_path, monkeypatch):
    sys.path.insert(0, str(REPO / "scripts"))
    import run_mission

    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros.domain_id))  # restored after the test (main sets it)

    first = ros.add(Node("infante_sim", context=ros.context))
    code = run_mission.main(["--scenario", "seed_mpc_pulse", "--controller", "mpc", "--duration", "1",
                             "--domain-id", str(ros.domain_id), "--out", str(tmp_path / "out")])
    assert code == 2
    assert not any((tmp_path / "out").iterdir())  # no half-made run directory
    assert first.context.ok()
    import os

    env = dict(os.environ)  # no claim passed: the look is what is tested
    node = subprocess.run([sys.executable, str(REPO / "scripts" / "start_node.py"), "sim", "--domain-id",
                           str(ros.domain_id)], capture_output=True, text=True, timeout=120, env=env)
    assert node.returncode == 2 and "is taken" in node.stderr and "Traceback" not in node.stderr


def test_an_established_run_outlasts_a_second_stack_that_leaves_and_stops_on_one_that_stays(ros):
    """The newcomer stops itself within its first 5 s (test_missions); the run that was there ignores a
    second stack that is gone within 5 s, and stops, naming it, only on one that stays."""
    from infante_sim.sim_node import STACK_GRACE_S, SimNode

    no_envelope = [Parameter("envelope_silent_s", value=0.0), Parameter("envelope_above_surface_m", value=100.0),
                   Parameter("envelope_max_pitch_rad", value=1.6), Parameter("initial_depth_m", value=100.0)]
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[Parameter("mode", value="paced")] + no_envelope))
    assert ros.spin_until(lambda: time.monotonic() - sim._born > STACK_GRACE_S + 0.5, 30) and not sim.interference
    import rclpy
    from rclpy.context import Context

    ros.add(Node("infante_guidance", context=ros.context))  # this stack's own guidance
    other = Context()  # a second stack's process: a DDS participant of its own
    rclpy.init(args=[], context=other, domain_id=ros.domain_id)
    passing = Node("infante_guidance", context=other)
    assert ros.spin_until(lambda: sim._second_stack_since is not None, 30)  # seen twice
    passing.destroy_node()
    rclpy.try_shutdown(context=other)  # it leaves (the newcomer refused itself)
    assert ros.spin_until(lambda: sim._second_stack_since is None, 30)  # gone again
    assert not sim.interference and not sim.finished
    ros.add(Node("infante_guidance", context=ros.context))  # a second stack that stays
    assert ros.spin_until(lambda: bool(sim.interference), 60)
    assert "another INFANTE stack" in sim.interference and "/infante_guidance" in sim.interference


# ------------------------------------------------------------------ bags: no implausible log time
def test_a_far_future_stamp_is_not_taken_as_log_time(ros, tmp_path):
    from rclpy.serialization import serialize_message
    from rosbags.highlevel import AnyReader

    from infante_bag.recorder_node import RecorderNode
    from infante_ros.conversions import time_to_ros

    rec = ros.add(RecorderNode(context=ros.context, parameter_overrides=[
        Parameter("bag", value=str(tmp_path / "bag")), Parameter("log_time", value="stamp"),
        Parameter("use_sim_time", value=True)]))
    for t in (0.0, 0.01, 2**31 - 1, 0.02):
        msg = odometry(0.0, 10.0, 0.0, 2.0, 0.0)
        msg.header.stamp = time_to_ros(t)
        rec._on_message(topics.ODOMETRY.name, serialize_message(msg))
    from tf2_msgs.msg import TFMessage

    rec._on_message(topics.TF.name, serialize_message(TFMessage()))  # no transform, no stamp: receive time
    rec.close()
    assert rec.implausible_stamps == {topics.ODOMETRY.name: 1}
    with AnyReader([tmp_path / "bag"]) as reader:
        assert reader.message_count == 5 and reader.duration < 10 * 10**9


# ------------------------------------------------------------------ scripts: checked before the work
@pytest.mark.parametrize("argv, says", [
    (["run_mission.py", "--scenario", "seed_mpc_pulse", "--out", ""], "--out ''"),
    (["run_mission.py", "--scenario", "seed_mpc_pulse", "--live", "8765", "--live-host", "no.such.host.invalid"],
     "--live-host"),
    (["bench.py", "model", "--json", "."], "--json ."),
    (["robustness.py", "--json", "."], "--json ."),
    (["start_node.py", "recorder", "--param", "bag:=."], "parameter 'bag'"),
    (["start_node.py", "recorder", "--param", "bag:=b", "--param", "compression:=rar"],
     "parameter 'compression'"),
    (["start_node.py", "mpc", "--param", "presets_file:=/"], "parameter 'presets_file'"),
    (["start_node.py", "gs", "--params-file", "/no/such.yaml"], "cannot start the node"),
])
def test_scripts_refuse_bad_output_and_parameters_in_one_line(tmp_path, argv, says, domain_id):
    import os

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    claim, fds = claim_args(domain_id) if argv[0] in ("run_mission.py", "start_node.py") else ([], ())
    run = subprocess.run([sys.executable, str(REPO / "scripts" / argv[0]), *argv[1:], *claim], capture_output=True,
                         text=True, timeout=120, cwd=tmp_path, env=env, pass_fds=fds)
    assert run.returncode == 2, (run.returncode, run.stderr[-500:])
    assert says in run.stderr and "Traceback" not in run.stderr, run.stderr[-500:]
    assert list(tmp_path.iterdir()) == []  # nothing made


def test_the_embedded_dask_cluster_serves_no_http_and_refuses_strangers():
    from distributed import Client

    from infante_missions.campaign_engine import close, open_client

    client, owned = open_client(None, 1)
    try:
        scheduler = owned[0].scheduler
        assert scheduler.http_server is None and "dashboard" not in scheduler.services
        assert all(client.run(lambda dask_worker: dask_worker.http_server is None).values())
        address = owned[0].scheduler_address
        assert address.startswith("tls://127.0.0.1:")
        with pytest.raises((OSError, TypeError, TimeoutError)):
            Client(address.replace("tls://", "tcp://"), timeout=3)  # no certificate: refused
    finally:
        close(client, owned)
