"""Faults and bad input, tried systematically (issue: reliability)."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import claim_args
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from infante_core.frames import euler_ned_to_enu, quaternion_from_euler
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from infante_msgs.msg import ActuatorCommand, DepthStamped, GuidanceSetpoint
from infante_ros.conversions import time_to_ros
from infante_sim.params import load_parameters
from infante_sim.simulator import SAFE_COMMAND

REPO = Path(__file__).resolve().parent.parent
PARAMS = load_parameters()
LIMIT = PARAMS.fin_limit
NASTY = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, 1e300, -1e300, 1e-300]),
                  st.floats(-100, 100))
FUZZ = settings(max_examples=1000, deadline=None, suppress_health_check=list(HealthCheck))


class Capture:
    """Stands in for ``publisher``: keeps what the node publishes, as a subscriber gets it (typed)."""

    def __init__(self, publisher):
        self.messages = []
        self.msg_type = publisher.msg_type

    def publish(self, msg):
        from rclpy.serialization import deserialize_message

        self.messages.append(deserialize_message(msg, self.msg_type) if isinstance(msg, bytes) else msg)


def assert_commands_safe(messages):
    for m in messages:
        values = (m.bow_plane_rad, m.stern_plane_rad, m.rudder_rad, m.thrust_n)
        assert all(math.isfinite(v) for v in values), values
        assert max(abs(v) for v in values[:3]) <= LIMIT + 1e-9, values
        assert PARAMS.thrust_min - 1e-9 <= m.thrust_n <= PARAMS.thrust_max + 1e-9, values


def odometry(t, z, theta, u, q, extra=0.0):
    """An Odometry message carrying exactly these values (ENU/FLU), finite or not: fields are set
    directly, so a non-finite pitch reaches the node as a non-finite orientation."""
    msg = Odometry()
    msg.header.stamp = time_to_ros(t if math.isfinite(t) and 0 <= t < 1e6 else 0.0)
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = 0.0, extra, -z
    if math.isfinite(theta):
        o = quaternion_from_euler(*euler_ned_to_enu(0.0, theta, 0.0))
    else:
        o = (0.0, theta, 0.0, 1.0)
    orientation = msg.pose.pose.orientation
    orientation.x, orientation.y, orientation.z, orientation.w = o
    msg.twist.twist.linear.x = u
    msg.twist.twist.angular.y = -q
    return msg


def setpoint_msg(t, depth, heading, speed):
    sp = GuidanceSetpoint(depth_m=depth, heading_rad=heading, surge_speed_mps=speed)
    sp.header.stamp = time_to_ros(max(0.0, t) if math.isfinite(t) else 0.0)
    return sp


@pytest.fixture(params=["mpc", "gs"])
def controller_node(request, ros):
    if request.param == "mpc":
        from infante_control.nodes.mpc_node import MpcNode as cls
    else:
        from infante_control.nodes.gs_node import GsNode as cls
    node = ros.add(cls(context=ros.context, parameter_overrides=[Parameter("wait_for_setpoint", value=False)]))
    node.pub_command, node.pub_status = Capture(node.pub_command), Capture(node.pub_status)
    return node


def test_controller_inputs_fuzzed_never_crash_nor_emit_a_bad_command(controller_node):
    node = controller_node
    node._on_setpoint(setpoint_msg(0.0, 15.0, 0.0, 2.0))
    clock = {"t": 0.0}

    @FUZZ
    @given(t_step=st.one_of(st.floats(-1, 1), st.just(math.nan)), z=NASTY, theta=NASTY, u=NASTY, q=NASTY,
           sp_depth=NASTY, sp_heading=NASTY, sp_speed=NASTY, depth=NASTY)
    def feed(t_step, z, theta, u, q, sp_depth, sp_heading, sp_speed, depth):
        t = clock["t"] + (t_step if math.isfinite(t_step) else 0.0)
        clock["t"] = max(clock["t"], t)
        before = node.rejected_inputs
        msg = odometry(t, z, theta, u, q)
        d = DepthStamped(depth_m=float(depth) if math.isfinite(depth) else depth)
        d.header.stamp = time_to_ros(t if math.isfinite(t) and 0 <= t < 1e6 else 0.0)
        node._on_depth(serialize_message(d))
        node._on_setpoint(setpoint_msg(t, sp_depth, sp_heading, sp_speed))
        node._on_odometry(serialize_message(msg))
        bad = not all(math.isfinite(v) for v in (z, theta, u, q, sp_depth, sp_heading, sp_speed, depth))
        if bad:
            assert node.rejected_inputs > before  # every non-finite input is counted

    feed()
    assert_commands_safe(node.pub_command.messages)
    assert node.pub_command.messages, "the fuzzed controller never produced a command"
    counts = [m.rejected_inputs for m in node.pub_status.messages]
    assert counts == sorted(counts) and 0 < counts[-1] <= node.rejected_inputs  # reported, never lost


def test_simulator_command_input_fuzzed(ros):
    """Any values, any stamps: out-of-window stamps are dropped and counted, non-finite values
    rejected and counted, the rest clipped; the state stays finite and the fins within limits."""
    from infante_sim.sim_node import MAX_LEAD_S, PACED_STAMP_WINDOW_S, SimNode

    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[
        Parameter("initial_depth_m", value=10.0), Parameter("mode", value="paced")]))

    @FUZZ
    @given(b=NASTY, s=NASTY, r=NASTY, thrust=NASTY, sec=st.one_of(st.integers(-10, 10**6), st.none()))
    def feed(b, s, r, thrust, sec):
        now = sim.sim.time
        sec = int(now) if sec is None else sec  # None: a stamp of now (to the second)
        rejected, dropped = sim.sim.rejected_commands, sim.dropped_commands
        msg = ActuatorCommand(bow_plane_rad=b, stern_plane_rad=s, rudder_rad=r, thrust_n=thrust, source="fuzz")
        msg.header.stamp.sec = sec
        sim._on_command(serialize_message(msg))
        sim.sim.step()
        assert all(math.isfinite(v) for v in sim.sim.state)
        if not -PACED_STAMP_WINDOW_S <= sec - now <= MAX_LEAD_S:
            assert sim.dropped_commands == dropped + 1 and sim.sim.rejected_commands == rejected
        elif not all(math.isfinite(v) for v in (b, s, r, thrust)):
            assert sim.sim.rejected_commands == rejected + 1
        c = sim.sim.command
        assert max(abs(v) for v in c[:3]) <= LIMIT and PARAMS.thrust_min <= c[3] <= PARAMS.thrust_max

    feed()


def test_guidance_odometry_input_fuzzed(ros):
    from infante_control.nodes.guidance_node import GuidanceNode

    node = ros.add(GuidanceNode(context=ros.context, parameter_overrides=[Parameter("period_s", value=0.05)]))
    node.pub_setpoint = Capture(node.pub_setpoint)
    clock = {"k": 0, "finite": 0}

    @FUZZ
    @given(x=NASTY, z=NASTY, u=NASTY)
    def feed(x, z, u):
        clock["k"] += 1
        published, rejected = len(node.pub_setpoint.messages), node.rejected_inputs
        node._on_odometry(serialize_message(odometry(round(clock["k"] * 0.05, 9), z, 0.0, u, 0.0, extra=x)))
        if all(math.isfinite(v) for v in (x, z, u)):  # a valid sample at a due instant: one setpoint
            clock["finite"] += 1
            assert len(node.pub_setpoint.messages) == published + 1 and node.rejected_inputs == rejected
        else:  # a non-finite field: refused and counted, nothing published
            assert len(node.pub_setpoint.messages) == published and node.rejected_inputs == rejected + 1

    feed()
    assert clock["finite"] > 100 and len(node.pub_setpoint.messages) == clock["finite"]
    for sp in node.pub_setpoint.messages:
        assert all(math.isfinite(v) for v in (sp.depth_m, sp.heading_rad, sp.surge_speed_mps, sp.cross_track_error_m))


def test_recorder_takes_any_bytes_without_dying(ros, tmp_path):
    from infante_bag.recorder_node import RecorderNode

    rec = ros.add(RecorderNode(bag=str(tmp_path / "b"), context=ros.context))

    @settings(max_examples=500, deadline=None)
    @given(st.binary(max_size=200))
    def feed(data):
        rec._on_message("/infante/actuator_command", data)

    feed()
    rec.close()
    from infante_bag.bag_reader import summary

    assert summary(tmp_path / "b")["message_count"] == rec.received["/infante/actuator_command"]


def test_odometry_loss_goes_safe_within_the_timeout_and_resumes(ros):
    from infante_control.nodes.mpc_node import MpcNode

    driver = ros.add(Node("driver", context=ros.context))
    from infante_ros import topics
    from infante_ros.qos import qos_from_spec

    pub_clock = driver.create_publisher(Clock, "/clock", qos_from_spec(topics.CLOCK))
    pub_odom = driver.create_publisher(Odometry, topics.ODOMETRY.name,
                                       qos_from_spec(topics.ODOMETRY))
    pub_depth = driver.create_publisher(DepthStamped, topics.DEPTH.name, qos_from_spec(topics.DEPTH))
    pub_sp = driver.create_publisher(GuidanceSetpoint, topics.SETPOINT.name, qos_from_spec(topics.SETPOINT))
    node = ros.add(MpcNode(context=ros.context, parameter_overrides=[
        Parameter("use_sim_time", value=True), Parameter("odometry_timeout_s", value=0.5)]))
    commands = []
    driver.create_subscription(ActuatorCommand, topics.ACTUATOR_COMMAND.name, commands.append,
                               qos_from_spec(topics.ACTUATOR_COMMAND))
    assert ros.spin_until(lambda: pub_odom.get_subscription_count() >= 1 and pub_clock.get_subscription_count() >= 1)
    ros.spin_until(lambda: False, 0.5)

    def tick(t, with_odometry):
        pub_clock.publish(Clock(clock=time_to_ros(t)))
        if with_odometry:
            pub_odom.publish(odometry(t, 10.0, 0.0, 2.0, 0.0))
            d = DepthStamped(depth_m=10.0)
            d.header.stamp = time_to_ros(t)
            pub_depth.publish(d)
            pub_sp.publish(setpoint_msg(t, 10.0, 0.0, 2.0))
        ns = int(round(t * 1e9))  # a condition, not a rate: the node has taken this instant before the next
        assert ros.spin_until(lambda: node.get_clock().now().nanoseconds >= ns, 30.0), t

    t = 0.0
    for _ in range(200):  # 2 s of healthy data
        tick(t, True)
        t = round(t + 0.01, 6)
    assert not node.safe and commands and commands[-1].source == "mpc"
    loss = t
    while t < loss + 2.0:
        tick(t, False)
        t = round(t + 0.01, 6)
        if node.safe:
            break
    assert node.safe, "odometry loss was not detected"
    detected = t - loss
    assert detected <= 0.5 + 0.25 + 0.05  # the timeout plus the check period (timeout / 2)
    ros.spin_until(lambda: any(c.source == "safe" for c in commands), 2.0)
    safe = [c for c in commands if c.source == "safe"][-1]
    assert (safe.bow_plane_rad, safe.stern_plane_rad, safe.thrust_n) == (SAFE_COMMAND[0], SAFE_COMMAND[1], 0.0)
    assert "odometry lost" in node.fault
    for _ in range(50):  # data is back
        tick(t, True)
        t = round(t + 0.01, 6)
    assert not node.safe and commands[-1].source == "mpc"


@pytest.mark.slow  # > 10 s; still part of make test
def test_killed_controller_process_leads_to_the_safe_command_and_a_readable_bag(ros, tmp_path):
    from rosbags.highlevel import AnyReader

    from infante_bag.bag_reader import load_series
    from infante_bag.recorder_node import RecorderNode
    from infante_control.nodes.guidance_node import GuidanceNode
    from infante_missions.scenario import load_scenario, stack_parameters
    from infante_sim.sim_node import SimNode

    scenario = dataclasses.replace(load_scenario("seed_mpc_pulse"), duration_s=12.0)
    plan = stack_parameters(scenario, "mpc", str(tmp_path / "bag"))
    # the envelope would end this run as lost 3 s after the kill (tested in test_integrity); here the
    # simulator's own safe command is what is looked at, so the silence bound is off
    plan["sim"].update(command_timeout_s=1.0, lockstep_hold_s=0.05, envelope_silent_s=0.0)
    sim_time = [Parameter("use_sim_time", value=True)]
    rec = ros.add(RecorderNode(context=ros.context, parameter_overrides=sim_time + [
        Parameter("bag", value=str(tmp_path / "bag"))]))
    ros.add(GuidanceNode(context=ros.context, parameter_overrides=sim_time + [
        Parameter(k, value=v) for k, v in plan["guidance"].items()]))
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id))
    claim, fds = claim_args(ros.domain_id)
    proc = subprocess.Popen([sys.executable, str(REPO / "scripts" / "start_node.py"), "mpc", *claim], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, pass_fds=fds)
    try:
        sim = ros.add(SimNode(context=ros.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in plan["sim"].items()]))
        assert ros.spin_until(lambda: sim.started, 60), "the controller process never subscribed"
        assert ros.spin_until(lambda: sim.sim.time >= 4.0, 60)
        killed_at = sim.sim.time
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        assert ros.spin_until(lambda: sim.finished, 120)
    finally:
        proc.kill()
    rec.close()
    assert sim.missed_commands > 0 and sim.sim.in_safe_mode
    act = load_series(tmp_path / "bag").actuators
    late = act["t"] > killed_at + 1.0 + 3.0  # timeout, then servo and thrust lags
    assert np.allclose(act["bow"][late], SAFE_COMMAND[0], atol=0.01)
    assert np.allclose(act["stern"][late], SAFE_COMMAND[1], atol=0.01)
    assert np.max(act["thrust"][act["t"] > killed_at + 1.0 + 5.0]) < 0.1 * 141.6 + 1.0
    with AnyReader([tmp_path / "bag"]) as reader:
        assert sum(1 for _ in reader.messages()) > 1000


def _far_outside_run(pitch_reference: float):
    from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
    from infante_control.mpc.autopilot import MpcAutopilot, load_preset
    from infante_missions.closed_loop import run
    from infante_sim.linearize import trimmed_state
    from infante_sim.model import IX
    from infante_sim.simulator import Simulator

    state = trimmed_state(PARAMS, 2.0, depth=40.0)
    state[IX["theta"]], state[IX["q"]], state[IX["w"]] = 0.5, 0.3, 0.4  # far beyond the 0.18 / 0.3 soft bounds
    sim = Simulator(PARAMS, dt=0.01, initial_state=state)

    class WithPitch(Guidance):
        def update(self, t, north, east, crab_rad=None, forward_speed_mps=None, measurement=None):
            return dataclasses.replace(super().update(t, north, east, crab_rad, forward_speed_mps, measurement),
                                       pitch_rad=pitch_reference)

    autopilot = MpcAutopilot(PARAMS, load_preset("tuned"))
    # 30 m up: the depth profile (0.45 m/s) lands at about 72 s
    return run(sim, autopilot, WithPitch(DepthProfile("constant", depth_m=10.0), SpeedProfile(2.0)), 110.0)


def test_mpc_started_far_outside_its_constraints_converges():
    out = _far_outside_run(0.0)
    o, status = out["odometry"], out["status"]
    assert np.all(np.isfinite(out["command"]["bow"])) and np.all(np.isfinite(out["command"]["stern"]))
    assert abs(o["z"][-1] - 10.0) < 0.05  # 30 m up, from 0.5 rad of pitch
    # the 0.3 rad/s pitch rate carries it to ~0.6 rad first (rate-limited fins); then inside the bound
    assert np.max(np.abs(o["theta"][o["t"] > 10])) < 0.2
    assert np.mean(status["fallback"]) < 0.05  # the QP stayed solvable


def test_mpc_with_an_infeasible_reference_keeps_a_feasible_qp_and_settles():
    out = _far_outside_run(0.5)  # 0.5 rad of pitch asked, 0.18 allowed
    o, status = out["odometry"], out["status"]
    assert np.mean(status["fallback"]) < 0.05
    late = o["t"] > 90
    assert np.max(np.abs(o["theta"][late])) < 0.2  # the bound wins over the reference
    assert np.ptp(o["z"][late]) < 0.05 and np.ptp(o["theta"][late]) < 0.005  # settled on a compromise
