"""The simulator node in lockstep and paced mode, spun in one process."""

from __future__ import annotations

import math

from infante_core.samples import ActuatorSample
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter

from infante_msgs.msg import ActuatorCommand, DepthStamped
from infante_ros.conversions import command_to_ros, odometry_from_ros, time_from_ros
from infante_sim.sim_node import COMMAND_QOS, SENSOR_QOS, TOPIC_COMMAND, TOPIC_DEPTH, TOPIC_ODOMETRY, SimNode


class EchoController(Node):
    """Answers every odometry sample at a command instant with a fixed command (or a bad one)."""

    def __init__(self, context, period=0.1, command=(0.0, 0.1, 0.0, 141.6), bad_every=0):
        super().__init__("echo_controller", context=context)
        self.period = period
        self.command = command
        self.bad_every = bad_every
        self.samples = []
        self.sent = 0
        self.pub = self.create_publisher(ActuatorCommand, TOPIC_COMMAND, COMMAND_QOS)
        self.create_subscription(Odometry, TOPIC_ODOMETRY, self.on_odom, SENSOR_QOS)

    def on_odom(self, msg):
        t = time_from_ros(msg.header.stamp)
        self.samples.append(odometry_from_ros(msg))
        k = t / self.period
        if abs(k - round(k)) < 1e-6:
            self.sent += 1
            cmd = self.command
            if self.bad_every and self.sent % self.bad_every == 0:
                cmd = (math.nan, 0.0, 0.0, 0.0)
            self.pub.publish(command_to_ros(ActuatorSample(t, *cmd, source="echo")))


def make_sim(ros, **overrides):
    params = {"dt_s": 0.01, "command_period_s": 0.1, "duration_s": 2.0, "wait_for_subscribers": 1,
              "initial_depth_m": 10.0, "wait_for_first_command": False}
    params.update(overrides)
    return ros.add(SimNode(context=ros.context,
                           parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]))


def test_lockstep_advances_exactly_one_step_per_tick_and_applies_commands(ros):
    ctrl = ros.add(EchoController(ros.context))
    depths = []
    listener = ros.add(Node("depth_listener", context=ros.context))
    listener.create_subscription(DepthStamped, TOPIC_DEPTH, lambda m: depths.append(m), SENSOR_QOS)
    sim = make_sim(ros)
    assert ros.spin_until(lambda: sim.finished, timeout=30)
    ros.spin_until(lambda: len(ctrl.samples) >= 201 and sim.applied_commands + sim.dropped_commands >= 21, timeout=2)
    # 2.0 s at 0.01 s: 200 steps, 201 published samples (t = 0 included), 21 command instants; the
    # simulator awaits the first 20 (the one for t = 2.0 s comes after the end: dropped)
    assert sim.sim.steps == 200
    assert len(ctrl.samples) == 201
    assert ctrl.sent == 21
    assert sim.applied_commands == 20 and sim.missed_commands == 0 and sim.dropped_commands == 1
    times = [s.time for s in ctrl.samples]
    assert all(abs(b - a - 0.01) < 1e-9 for a, b in zip(times, times[1:]))
    # the stern plane was applied: positive stern plane pitches the nose down (theta < 0)
    assert ctrl.samples[-1].theta < -0.005
    assert sim.sim.state[13] > 0.09
    assert len(depths) == 201 and abs(depths[0].depth_m - 10.0) < 1e-9


def test_non_finite_commands_are_rejected_counted_and_the_last_valid_one_held(ros):
    ros.add(EchoController(ros.context, bad_every=2))
    sim = make_sim(ros, lockstep_hold_s=0.05)
    assert ros.spin_until(lambda: sim.finished, timeout=30)
    assert sim.sim.rejected_commands == 10
    assert all(math.isfinite(v) for v in sim.sim.state)
    assert abs(sim.sim.command[1] - 0.1) < 1e-12  # the last valid stern command is held


def test_paced_mode_runs_near_the_requested_real_time_factor(ros):
    import time

    sim = make_sim(ros, mode="paced", real_time_factor=10.0, duration_s=1.0, wait_for_subscribers=0,
                   start_settle_s=0.0)
    start = time.monotonic()
    assert ros.spin_until(lambda: sim.finished, timeout=10)
    elapsed = time.monotonic() - start
    assert sim.sim.steps == 100
    assert elapsed > 0.09  # cannot run faster than asked (1 s of sim at RTF 10)
