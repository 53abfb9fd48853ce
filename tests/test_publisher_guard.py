"""A single-publisher topic is held to one publisher from the intruder's first message (issue 40).

The intruder is a publisher in a DDS participant of its own (another rclpy context) that publishes
and is gone within milliseconds, far inside the graph check's 0.25 s: the guarded reader refuses
its messages all the same, because it reads DDS's matched count (every writer it has ever matched)
when it takes each message.
"""

from __future__ import annotations

import time

import pytest
from rclpy.node import Node

from infante_ros import topics
from infante_ros.qos import qos_from_spec


def _hit_and_run(domain_id: int, msg_type, topic: str, messages, qos) -> float:
    """A publisher in its own participant: it waits to match a reader, publishes ``messages``, and is gone [s alive]."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(args=[], context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node("intruder", context=context)
        pub = node.create_publisher(msg_type, topic, qos)
        deadline = time.monotonic() + 30.0
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.0005)
        born = time.monotonic()
        for message in messages:
            pub.publish(message)
        node.destroy_publisher(pub)
        node.destroy_node()
        return time.monotonic() - born
    finally:
        rclpy.try_shutdown(context=context)


def test_a_publisher_that_lives_a_millisecond_is_refused_from_its_first_message_and_named(ros):
    from std_msgs.msg import Float64

    from infante_ros.publisher_guard import PublisherGuard

    taken, told = [], []
    owner = ros.add(Node("owner", context=ros.context))
    reader = ros.add(Node("reader", context=ros.context))
    guard = PublisherGuard(reader, told.append)
    qos = qos_from_spec(topics.ODOMETRY)
    guard.subscription(Float64, "/guarded", lambda m: taken.append(m.data), qos)
    legit = owner.create_publisher(Float64, "/guarded", qos)
    assert ros.spin_until(lambda: legit.get_subscription_count() >= 1, 30)
    legit.publish(Float64(data=1.0))
    assert ros.spin_until(lambda: taken == [1.0], 30)
    alive = _hit_and_run(ros.domain_id, Float64, "/guarded", [Float64(data=66.0)] * 30, qos)
    assert alive < 0.05  # gone long before any look at the graph (every 0.25 s)
    assert ros.spin_until(lambda: bool(guard.interference), 30)
    ros.spin_until(lambda: False, 0.5)  # everything that was on its way has come
    assert taken == [1.0]  # not one of the 30 readings taken
    assert "2 publishers have matched /guarded" in guard.interference and told == [guard.interference]
    legit.publish(Float64(data=2.0))
    ros.spin_until(lambda: False, 0.5)
    assert taken == [1.0] and guard.refused["/guarded"] >= 1  # the topic is refused for good


def test_the_estimator_refuses_a_dvl_burst_from_a_passing_publisher_and_its_run_stops(ros):
    """30 readings sharing one stamp, 2 m/s off, from a publisher that lives milliseconds: not fused, named."""
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from infante_nav.nav_node import NavNode
    from rclpy.parameter import Parameter

    from infante_ros.conversions import dvl_to_ros

    sim = ros.add(Node("infante_sim", context=ros.context))
    sim_dvl = sim.create_publisher(TwistWithCovarianceStamped, topics.DVL.name, qos_from_spec(topics.DVL))
    nav = ros.add(NavNode(context=ros.context, parameter_overrides=[Parameter("initial_depth_m", value=10.0)]))
    fused = []
    original = nav._aiding
    nav._aiding = lambda *a: (fused.append(a[0]), original(*a))
    assert ros.spin_until(lambda: sim_dvl.get_subscription_count() >= 1, 30)
    burst = [dvl_to_ros(1.0, (4.0, 0.0, 0.0), 1e-4)] * 30
    _hit_and_run(ros.domain_id, TwistWithCovarianceStamped, topics.DVL.name, burst, qos_from_spec(topics.DVL))
    assert ros.spin_until(lambda: bool(nav.interference), 30)
    ros.spin_until(lambda: False, 0.5)
    assert fused == []  # no reading of the burst reached the filter's input
    assert "/infante/dvl" in nav.interference and "refused from its first message" in nav.interference


def test_the_simulator_guard_is_what_refuse_interference_switches(ros):
    """With refuse_interference:=false (upset tests put a foreign commander on purpose) the second publisher
    is noted and its commands are taken; by default the run stops."""
    from rclpy.parameter import Parameter

    from infante_msgs.msg import ActuatorCommand
    from infante_sim.sim_node import SimNode

    for refuse in (True, False):
        sim = ros.add(SimNode(context=ros.context, parameter_overrides=[
            Parameter("refuse_interference", value=refuse), Parameter("wait_for_first_command", value=False)]))
        qos = qos_from_spec(topics.ACTUATOR_COMMAND)
        first = ros.add(Node(f"controller_{refuse}", context=ros.context)).create_publisher(
            ActuatorCommand, topics.ACTUATOR_COMMAND.name, qos)
        assert ros.spin_until(lambda first=first: first.get_subscription_count() >= 1, 30)
        _hit_and_run(ros.domain_id, ActuatorCommand, topics.ACTUATOR_COMMAND.name, [ActuatorCommand()], qos)
        assert ros.spin_until(lambda sim=sim: bool(sim.guard.interference or sim.guard.noted), 30)
        assert bool(sim.interference) == refuse and sim.finished == refuse
        ros.nodes.remove(sim)
        ros.executor.remove_node(sim)
        sim.destroy_node()


@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_a_controller_judges_a_stamp_against_the_clock_that_has_arrived(ros, controller):
    """A /clock message waiting in the reader (the executor's turn not come yet) is taken before a fresh
    sample is refused as ahead of the clock: the sample is not refused."""
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from infante_ros.conversions import time_to_ros

    if controller == "mpc":
        from infante_control.nodes.mpc_node import MpcNode as cls
    else:
        from infante_control.nodes.gs_node import GsNode as cls
    node = ros.add(cls(context=ros.context, parameter_overrides=[Parameter("use_sim_time", value=True)]))
    clock = ros.add(Node("clock_source", context=ros.context)).create_publisher(Clock, "/clock", 1)
    assert ros.spin_until(lambda: clock.get_subscription_count() >= 1, 30)
    clock.publish(Clock(clock=time_to_ros(5.0)))
    deadline = time.monotonic() + 30.0
    while node._time_source._clock_sub.handle.get_publisher_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.2)  # delivered to the reader, not taken (nothing spins)
    assert node._now() == 0.0
    assert not node._stamp_refused("odometry", 5.0)  # 5 s "ahead" of the stale clock: refreshed first
    assert node._now() == pytest.approx(5.0) and node.clock_refreshed == 1 and node.refused_ahead == 0
    assert node._stamp_refused("odometry", 9.0) and node.refused_ahead == 1  # truly ahead: refused, counted
