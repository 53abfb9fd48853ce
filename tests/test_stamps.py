"""Stamp attacks: no single message, however stamped, can silence a node or take it over."""

from __future__ import annotations

import pytest
from geometry_msgs.msg import TwistStamped
from infante_core.samples import WaterVelocitySample
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from test_faults import Capture, odometry, setpoint_msg

from infante_msgs.msg import ActuatorCommand, ControllerStatus, DepthStamped, GuidanceSetpoint
from infante_ros import topics
from infante_ros.conversions import time_from_ros, time_to_ros, water_velocity_to_ros
from infante_ros.qos import qos_from_spec

FAR_FUTURE_S = 2_000_000.0


def far_future_odometry() -> Odometry:
    msg = odometry(0.0, 10.0, 0.0, 2.0, 0.0)
    msg.header.stamp = time_to_ros(FAR_FUTURE_S)
    return msg


class Driver:
    """Publishes /clock, odometry, depth and setpoint at 100 Hz of sim time; captures commands."""

    def __init__(self, ros, watch=None):
        self.ros = ros
        self.watch = watch  # the node under test: each tick waits until its clock has taken the tick's time
        node = self.node = ros.add(Node("stamp_driver", context=ros.context))
        self.water = node.create_publisher(TwistStamped, topics.WATER_VELOCITY.name,
                                           qos_from_spec(topics.WATER_VELOCITY))
        self.clock = node.create_publisher(Clock, "/clock", qos_from_spec(topics.CLOCK))
        self.odom = node.create_publisher(Odometry, topics.ODOMETRY.name, qos_from_spec(topics.ODOMETRY))
        self.depth = node.create_publisher(DepthStamped, topics.DEPTH.name, qos_from_spec(topics.DEPTH))
        self.setpoint = node.create_publisher(GuidanceSetpoint, topics.SETPOINT.name, qos_from_spec(topics.SETPOINT))
        self.commands: list[ActuatorCommand] = []
        self.status: list[ControllerStatus] = []
        node.create_subscription(ActuatorCommand, topics.ACTUATOR_COMMAND.name, self.commands.append,
                                 qos_from_spec(topics.ACTUATOR_COMMAND))
        node.create_subscription(ControllerStatus, topics.CONTROLLER_STATUS.name, self.status.append,
                                 qos_from_spec(topics.CONTROLLER_STATUS))
        self.t = 0.0

    def connect(self):
        assert self.ros.spin_until(lambda: self.odom.get_subscription_count() >= 1
                                   and self.clock.get_subscription_count() >= 1)
        self.ros.spin_until(lambda: False, 0.5)

    def tick(self, depth_setpoint: float = 10.0, water_speed: float | None = None):
        t = self.t
        self.clock.publish(Clock(clock=time_to_ros(t)))
        self.odom.publish(odometry(t, 10.0, 0.0, 2.0, 0.0))
        if water_speed is not None:
            self.water.publish(water_velocity_to_ros(WaterVelocitySample(t, water_speed, 0.0, 0.0)))
        d = DepthStamped(depth_m=10.0)
        d.header.stamp = time_to_ros(t)
        self.depth.publish(d)
        self.setpoint.publish(setpoint_msg(t, depth_setpoint, 0.0, 2.0))
        if self.watch is None:
            self.ros.spin_until(lambda: False, 0.004)
        else:  # a condition, not a rate: however loaded the machine, the node is at this instant before the next
            ns = int(round(t * 1e9))
            assert self.ros.spin_until(lambda: self.watch.get_clock().now().nanoseconds >= ns, 30.0), t
        self.t = round(t + 0.01, 6)

    def commands_after(self, t: float) -> list[ActuatorCommand]:
        return [c for c in self.commands if time_from_ros(c.header.stamp) > t]


@pytest.fixture(params=["mpc", "gs"])
def controller(request, ros):
    if request.param == "mpc":
        from infante_control.nodes.mpc_node import MpcNode as cls
    else:
        from infante_control.nodes.gs_node import GsNode as cls
    node = ros.add(cls(context=ros.context, parameter_overrides=[Parameter("use_sim_time", value=True)]))
    driver = Driver(ros, watch=node)
    driver.connect()
    return node, driver


def test_one_far_future_odometry_cannot_silence_a_controller(controller):
    node, driver = controller
    for _ in range(100):
        driver.tick()
    attack = driver.t
    driver.odom.publish(far_future_odometry())
    # the node keeps the newest sample only: wait until it has taken this one before the next real one
    assert driver.ros.spin_until(lambda: node.rejected_inputs >= 1, 30)
    for _ in range(100):
        driver.tick()
    after = driver.commands_after(attack)
    assert len(after) >= 8 and all(c.source == node.autopilot.name for c in after)
    assert not node.safe and node.rejected_inputs == 1
    assert driver.status[-1].rejected_inputs == 1


#: Bytes that are no message of any type (a string length past the end): what a broken or hostile raw publisher sends.
JUNK = b"\x00\x01\x00\x00" + b"\xff" * 40


def test_bytes_that_are_no_message_cannot_silence_a_controller(controller):
    """The sensor inputs are raw subscriptions (infante_ros.cdr_inputs): junk is refused and counted, never a crash."""
    node, driver = controller
    for _ in range(100):
        driver.tick(water_speed=2.0)
    attack = driver.t
    for publisher in (driver.odom, driver.depth, driver.water):
        publisher.publish(JUNK)  # Publisher.publish of bytes: published as they are
        assert driver.ros.spin_until(lambda n=node.rejected_inputs: node.rejected_inputs > n, 30)
    for _ in range(100):
        driver.tick(water_speed=2.0)
    after = driver.commands_after(attack)
    assert len(after) >= 8 and all(c.source == node.autopilot.name for c in after)
    assert not node.safe and node.rejected_inputs == 3 and driver.status[-1].rejected_inputs == 3


def test_one_far_future_setpoint_cannot_take_a_controller_over(controller):
    """The guidance setpoint stamped 2e6 s asks 17 m; the real ones keep asking 10 m and win."""
    node, driver = controller
    for _ in range(100):
        driver.tick()
    driver.setpoint.publish(setpoint_msg(FAR_FUTURE_S, 17.0, 0.0, 2.0))
    for _ in range(100):
        driver.tick()
    assert node.setpoint.depth_m == 10.0 and node.setpoint_time < FAR_FUTURE_S
    assert node.rejected_inputs == 1 and len(driver.commands_after(1.0)) >= 8


def test_guidance_keeps_publishing_after_a_far_future_odometry(ros):
    from infante_control.nodes.guidance_node import GuidanceNode

    guidance = ros.add(GuidanceNode(context=ros.context, parameter_overrides=[Parameter("use_sim_time", value=True)]))
    driver = Driver(ros, watch=guidance)
    setpoints: list[GuidanceSetpoint] = []
    driver.ros.nodes[-1].create_subscription(GuidanceSetpoint, topics.SETPOINT.name, setpoints.append,
                                             qos_from_spec(topics.SETPOINT))
    driver.setpoint = type("Muted", (), {"publish": lambda self, m: None})()  # only guidance publishes here
    driver.connect()
    for _ in range(50):
        driver.tick()
    driver.odom.publish(far_future_odometry())
    attack = driver.t
    assert driver.ros.spin_until(lambda: guidance.rejected_inputs >= 1, 30)  # taken before the next real one
    for _ in range(50):
        driver.tick()
    assert guidance.rejected_inputs == 1
    assert len([s for s in setpoints if time_from_ros(s.header.stamp) > attack]) >= 4


def test_guidance_refuses_bytes_that_are_no_odometry_and_goes_on(ros):
    from infante_control.nodes.guidance_node import GuidanceNode

    guidance = ros.add(GuidanceNode(context=ros.context))
    guidance.pub_setpoint = Capture(guidance.pub_setpoint)
    guidance._on_odometry(JUNK)
    assert guidance.rejected_inputs == 1 and not guidance.pub_setpoint.messages
    guidance._on_odometry(serialize_message(odometry(0.0, 10.0, 0.0, 2.0, 0.0)))
    assert guidance.rejected_inputs == 1 and len(guidance.pub_setpoint.messages) == 1


def test_the_simulator_takes_only_the_command_for_the_instant_it_awaits(ros):
    """Lockstep: a far-future, a stale and a negative stamp, and bytes that are no command, are dropped and
    counted; none releases the wait."""
    from infante_sim.sim_node import SimNode
    from infante_sim.simulator import SAFE_COMMAND

    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[
        Parameter("initial_depth_m", value=10.0), Parameter("lockstep_hold_s", value=30.0)]))
    sim._start()
    assert sim.waiting_for == 0.0
    for sec in (FAR_FUTURE_S, 5.0, -3.0):
        msg = ActuatorCommand(bow_plane_rad=0.3, stern_plane_rad=0.0, rudder_rad=0.0, thrust_n=0.0, source="foe")
        msg.header.stamp = time_to_ros(sec) if sec >= 0 else time_to_ros(0.0)
        if sec < 0:
            msg.header.stamp.sec = -3
        sim._on_command(serialize_message(msg))
        assert sim.waiting_for == 0.0 and sim.sim.time == 0.0
    sim._on_command(JUNK)  # no command at all: dropped and counted too
    assert sim.waiting_for == 0.0 and sim.dropped_commands == 4
    assert sim.applied_commands == 0 and sim.sim.command[0] != 0.3
    good = ActuatorCommand(bow_plane_rad=0.05, stern_plane_rad=0.0, rudder_rad=0.0, thrust_n=150.0, source="mpc")
    good.header.stamp = time_to_ros(0.0)
    sim._on_command(serialize_message(good))
    assert sim.applied_commands == 1 and sim.sim.time == pytest.approx(0.1)
    assert sim.sim.command[0] == 0.05 and SAFE_COMMAND[0] != 0.05


def test_the_paced_simulator_falls_back_to_the_safe_command_by_default(ros):
    from infante_sim.sim_node import SimNode
    from infante_sim.simulator import SAFE_COMMAND

    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[
        Parameter("initial_depth_m", value=10.0), Parameter("mode", value="paced")]))
    assert sim.get_parameter("command_timeout_s").value == 1.0
    for _ in range(150):  # 1.5 s without a command
        sim.sim.step()
    assert sim.sim.in_safe_mode  # thrust off, planes nose-up (SAFE_COMMAND) until a command is accepted
    for _ in range(200):
        sim.sim.step()
    assert abs(sim.sim.state[12] - SAFE_COMMAND[0]) < 1e-3 and abs(sim.sim.state[13] - SAFE_COMMAND[1]) < 1e-3


def test_a_depth_reading_that_disagrees_with_odometry_is_refused(controller):
    """An injected 10 999 m depth reading at 10 m: refused and counted; the fins stay calm."""
    node, driver = controller
    for _ in range(50):
        driver.tick()
    real_depth = driver.depth.publish

    def lying(msg):
        msg.depth_m = 10_999.0
        real_depth(msg)

    driver.depth.publish = lying
    for _ in range(50):
        driver.tick()
    assert node.rejected_inputs >= 4  # each control instant's reading
    after = driver.commands_after(0.5)
    assert after and max(abs(c.bow_plane_rad) for c in after) < 0.1


def test_a_setpoint_beyond_the_vehicle_depth_rating_is_refused(controller):
    node, driver = controller
    for _ in range(30):
        driver.tick()
    driver.setpoint.publish(setpoint_msg(driver.t, 10_000.0, 0.0, 2.0))
    for _ in range(30):
        driver.tick()
    assert node.rejected_inputs == 1 and node.setpoint.depth_m == 10.0


def test_the_controllers_schedule_on_the_speed_log_and_refuse_a_broken_one(controller):
    """Odometry says 2.0 m/s over ground, the speed log 1.5 m/s through the water (a following current):
    both controllers schedule on 1.5 (the MPC snaps to its grid, the GS low-passes); a 40 m/s reading is
    refused and counted, and the schedule stays."""
    node, driver = controller
    for _ in range(600):
        driver.tick(water_speed=1.5)
    assert driver.status and driver.status[-1].scheduled_speed_mps == pytest.approx(1.5, abs=0.05)
    rejected = node.rejected_inputs
    for k in range(50):  # each broken reading taken before the next is sent: none overwritten unread (depth 1)
        driver.tick(water_speed=40.0)
        assert driver.ros.spin_until(lambda k=k: node.rejected_inputs >= rejected + k + 1, 30.0)
    assert node.rejected_inputs == rejected + 50  # every one refused, nothing else
    def reported() -> bool:
        return bool(driver.status) and driver.status[-1].rejected_inputs >= rejected + 50

    for _ in range(100):  # the next control instant's status says so
        if reported():
            break
        driver.tick(water_speed=40.0)
        driver.ros.spin_until(reported, 1.0)
    assert reported()
    assert driver.status[-1].scheduled_speed_mps == pytest.approx(1.5, abs=0.05)
    assert driver.status[-1].mode == "tracking"


def test_the_refusal_log_after_an_idle_spell_allows_a_burst_not_the_whole_spell():
    """A node quiet for 1000 s gets its burst back (5 lines), not 1000 lines: the bucket is capped."""
    from infante_core.stamps import RefusalLog, TokenBucket

    lines, t = [], [0.0]
    log = RefusalLog(lines.append, TokenBucket(rate_per_s=1.0, burst=5, clock=lambda: t[0]))
    for k in range(20):
        log(f"refusal {k}")
    assert len(lines) == 5  # the burst, then nothing within the same instant
    t[0] = 1000.0
    for k in range(20):
        log(f"late refusal {k}")
    assert len(lines) == 10, lines
    assert lines[5] == "late refusal 0 (15 more refusals not logged)"
