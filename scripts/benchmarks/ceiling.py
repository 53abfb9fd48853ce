"""The rclpy ceiling of the stack's lockstep exchange: the same topics, QoS, message sizes and rates, no work.

A minimal simulator, guidance, controller and recorder on one context and one executor, as
:func:`infante_missions.stack.run_in_process` runs the real ones: per 0.01 s step the simulator
publishes /clock, odometry, /tf, depth and the measured fins (pre-built messages, only the
stamps change), every 0.1 s the speed log; the guidance answers each 0.1 s odometry with a
setpoint, the controller answers the odometry and the setpoint of the instant with a command
and a status, and the simulator steps the next 0.1 s when the command arrives. The recorder
takes every topic serialized, as deep as the real one (every /clock message too), and only
counts. Typed (the default): every node publishes and takes rclpy's typed messages, the plain
rclpy ping-pong the issue names. With ``raw``, the stack's own data paths: every message but the
recorder's is published pre-serialized (:mod:`infante_ros.instant_messages`,
:mod:`infante_ros.control_messages`), and the controller, the guidance and the simulator take
their inputs as bytes (the controller its setpoint typed), as :mod:`infante_ros.cdr_inputs` lets
the real ones. What the real stack does beyond this (the model, the control laws, the checks, the
MCAP writing) is its work: ``stack_efficiency`` = stack RTF / the typed RTF,
``stack_efficiency_vs_raw_ceiling`` = stack RTF / the raw RTF (``bench.py stack``).
"""

from __future__ import annotations

import collections
import functools
import struct
import time

import rclpy
from geometry_msgs.msg import TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage

from infante_bag.recorder_node import RECORD_DEPTH
from infante_missions.stack import SPIN_CHUNK_S
from infante_msgs.msg import ActuatorCommand, ControllerStatus, DepthStamped, GuidanceSetpoint
from infante_ros import topics
from infante_ros.cdr_templates import CdrTemplate, raw_sender, stamp_parts
from infante_ros.qos import qos_from_spec
from infante_ros.spin import WallChunkSpinner, long_lived_frozen

_CDR_STAMP = struct.Struct("<iI")
STEP_S = 0.01
STEPS_PER_COMMAND = 10


def _stamp(msg, t: float) -> None:
    sec = int(t)
    msg.sec, msg.nanosec = sec, int(round((t - sec) * 1e9))


class _Sim(Node):
    def __init__(self, context: Context, duration_s: float, raw: bool = False):
        super().__init__("ceiling_sim", context=context)
        self.raw = raw
        self.steps_total = int(round(duration_s / STEP_S))
        self.step = 0
        self.finished = False
        pub = self.create_publisher
        self.pubs = {spec.name: pub(cls, spec.name, qos_from_spec(spec)) for spec, cls in (
            (topics.CLOCK, Clock), (topics.ODOMETRY, Odometry), (topics.TF, TFMessage), (topics.DEPTH, DepthStamped),
            (topics.ACTUATOR_STATE, ActuatorCommand), (topics.WATER_VELOCITY, TwistStamped))}
        self.clock = Clock()
        self.odom = Odometry()
        self.odom.header.frame_id, self.odom.child_frame_id = "odom", "base_link"
        self.odom.pose.covariance = [0.01] * 36
        self.odom.twist.covariance = [0.01] * 36
        transform = TransformStamped()
        transform.header.frame_id, transform.child_frame_id = "odom", "base_link"
        self.tf = TFMessage(transforms=[transform])
        self.depth = DepthStamped()
        self.actual = ActuatorCommand(source="sim_actual")
        self.water = TwistStamped()
        self.water.header.frame_id = "base_link"
        self.create_subscription(ActuatorCommand, topics.ACTUATOR_COMMAND.name, self._on_command,
                                 qos_from_spec(topics.ACTUATOR_COMMAND), raw=raw)
        stamp = ("header.stamp.sec", "header.stamp.nanosec")
        self.templates = [(raw_sender(self.pubs[name]), CdrTemplate(msg, fields).encode) for name, msg, fields in (
            (topics.CLOCK.name, self.clock, ("clock.sec", "clock.nanosec")), (topics.ODOMETRY.name, self.odom, stamp),
            (topics.TF.name, self.tf, ("transforms.0.header.stamp.sec", "transforms.0.header.stamp.nanosec")),
            (topics.DEPTH.name, self.depth, stamp), (topics.ACTUATOR_STATE.name, self.actual, stamp))]
        self.water_template = CdrTemplate(self.water, stamp).encode

    def publish_step(self) -> None:
        t = self.step * STEP_S
        if self.raw:  # pre-serialized, only the stamps patched: as the real simulator publishes
            sec, nanosec = stamp_parts(t)
            for send, encode in self.templates[:4]:
                send(encode(sec, nanosec))
            if self.step % STEPS_PER_COMMAND == 0:
                self.pubs[topics.WATER_VELOCITY.name].publish(self.water_template(sec, nanosec))
            send, encode = self.templates[4]
            send(encode(sec, nanosec))
            return
        for stamp in (self.clock.clock, self.odom.header.stamp, self.tf.transforms[0].header.stamp,
                      self.depth.header.stamp, self.actual.header.stamp):
            _stamp(stamp, t)
        p = self.pubs
        p[topics.CLOCK.name].publish(self.clock)
        p[topics.ODOMETRY.name].publish(self.odom)
        p[topics.TF.name].publish(self.tf)
        p[topics.DEPTH.name].publish(self.depth)
        if self.step % STEPS_PER_COMMAND == 0:
            _stamp(self.water.header.stamp, t)
            p[topics.WATER_VELOCITY.name].publish(self.water)
        p[topics.ACTUATOR_STATE.name].publish(self.actual)

    def _on_command(self, msg: ActuatorCommand) -> None:
        if self.finished:
            return
        for _ in range(STEPS_PER_COMMAND):
            self.step += 1
            self.publish_step()
            if self.step >= self.steps_total:
                self.finished = True
                return


def _stamp_ns(msg) -> int:
    """The header stamp [ns] of a typed message, or of its little-endian CDR bytes (a raw subscription's)."""
    if isinstance(msg, bytes):
        sec, nanosec = _CDR_STAMP.unpack_from(msg, 4)
    else:
        sec, nanosec = msg.header.stamp.sec, msg.header.stamp.nanosec
    return sec * 1_000_000_000 + nanosec


class _Guidance(Node):
    def __init__(self, context: Context, raw: bool = False):
        super().__init__("ceiling_guidance", context=context)
        self.pub = self.create_publisher(GuidanceSetpoint, topics.SETPOINT.name, qos_from_spec(topics.SETPOINT))
        self.setpoint = GuidanceSetpoint()
        self.send = raw_sender(self.pub) if raw else None
        self.encode = CdrTemplate(self.setpoint, ("header.stamp.sec", "header.stamp.nanosec")).encode
        self.create_subscription(Odometry, topics.ODOMETRY.name, self._on_odometry, qos_from_spec(topics.ODOMETRY, 1),
                                 raw=raw)

    def _on_odometry(self, msg) -> None:
        ns = _stamp_ns(msg)
        if ns % 100_000_000 == 0:
            if self.send is not None:
                self.send(self.encode(*divmod(ns, 1_000_000_000)))
            else:
                self.setpoint.header.stamp = msg.header.stamp
                self.pub.publish(self.setpoint)


class _Controller(Node):
    def __init__(self, context: Context, raw: bool = False):
        super().__init__("ceiling_controller", context=context)
        self.pub_command = self.create_publisher(ActuatorCommand, topics.ACTUATOR_COMMAND.name,
                                                 qos_from_spec(topics.ACTUATOR_COMMAND))
        self.pub_status = self.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS.name,
                                                qos_from_spec(topics.CONTROLLER_STATUS))
        self.command = ActuatorCommand(source="mpc")
        self.status = ControllerStatus(controller="mpc", mode="tracking", solver_status="solved")
        stamp = ("header.stamp.sec", "header.stamp.nanosec")
        self.raw = [(raw_sender(self.pub_command), CdrTemplate(self.command, stamp).encode),
                    (raw_sender(self.pub_status), CdrTemplate(self.status, stamp).encode)] if raw else None
        self.odometry_ns = -1
        self.setpoint_ns = -2
        self.answered_ns = -1
        # raw: the stack's data paths (its controllers read the sensors' bytes, the setpoint typed)
        for spec, cls, callback, as_bytes in ((topics.ODOMETRY, Odometry, self._on_odometry, raw),
                                              (topics.SETPOINT, GuidanceSetpoint, self._on_setpoint, False),
                                              (topics.DEPTH, DepthStamped, None, raw),
                                              (topics.ACTUATOR_STATE, ActuatorCommand, None, raw),
                                              (topics.WATER_VELOCITY, TwistStamped, None, raw)):
            self.create_subscription(cls, spec.name, callback or (lambda _msg: None), qos_from_spec(spec, 1),
                                     raw=as_bytes)

    def _on_odometry(self, msg) -> None:
        self.odometry_ns = _stamp_ns(msg)
        self._answer()

    def _on_setpoint(self, msg: GuidanceSetpoint) -> None:
        self.setpoint_ns = _stamp_ns(msg)
        self._answer()

    def _answer(self) -> None:
        if self.setpoint_ns == self.odometry_ns and self.setpoint_ns != self.answered_ns:
            self.answered_ns = self.setpoint_ns
            stamp = divmod(self.setpoint_ns, 1_000_000_000)
            if self.raw is not None:
                for send, encode in self.raw:
                    send(encode(*stamp))
                return
            self.command.header.stamp.sec, self.command.header.stamp.nanosec = stamp
            self.status.header.stamp.sec, self.status.header.stamp.nanosec = stamp
            self.pub_command.publish(self.command)
            self.pub_status.publish(self.status)


class _Recorder(Node):
    def __init__(self, context: Context):
        super().__init__("ceiling_recorder", context=context)
        self.received: collections.Counter = collections.Counter()  # messages per topic
        classes = {"rosgraph_msgs/msg/Clock": Clock, "nav_msgs/msg/Odometry": Odometry,
                   "tf2_msgs/msg/TFMessage": TFMessage, "infante_msgs/msg/DepthStamped": DepthStamped,
                   "infante_msgs/msg/ActuatorCommand": ActuatorCommand, "geometry_msgs/msg/TwistStamped": TwistStamped,
                   "infante_msgs/msg/GuidanceSetpoint": GuidanceSetpoint,
                   "infante_msgs/msg/ControllerStatus": ControllerStatus}
        for spec in (topics.CLOCK, topics.ODOMETRY, topics.TF, topics.DEPTH, topics.ACTUATOR_STATE,
                     topics.WATER_VELOCITY, topics.SETPOINT, topics.ACTUATOR_COMMAND, topics.CONTROLLER_STATUS):
            self.create_subscription(classes[spec.msgtype], spec.name, functools.partial(self._on_message, spec.name),
                                     qos_from_spec(spec, depth=RECORD_DEPTH), raw=True)

    def _on_message(self, topic: str, data: bytes) -> None:
        self.received[topic] += 1


def _all_matched(nodes: list[Node]) -> bool:
    """Whether every publisher of ``nodes`` has matched every subscription the nodes hold on its topic."""
    readers = collections.Counter(s.topic_name for node in nodes for s in node.subscriptions)
    return all(p.get_subscription_count() >= readers[p.topic_name]
               for node in nodes for p in node.publishers if p.topic_name in readers)


def ceiling(duration_s: float, domain_id: int, raw: bool = False) -> dict:
    """Sim seconds per wall second of the ping-pong over ``duration_s`` of sim time (EventsExecutor).

    ``raw``: the stack's data paths (pre-serialized bytes out, only the stamps patched; the
    sensors and commands taken as bytes); else rclpy's typed messages (the minimal rclpy ping-pong).
    ``received``: the recorder's messages per topic (after a 0.5 s drain, as the stack's end).
    """
    from rclpy.experimental import EventsExecutor

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    executor = EventsExecutor(context=context)
    nodes = [_Recorder(context), _Guidance(context, raw), _Controller(context, raw)]
    sim = _Sim(context, duration_s, raw)
    nodes.append(sim)
    for node in nodes:
        executor.add_node(node)
    try:
        settle = time.monotonic() + 60.0  # a condition, not a rate: every reader matched, however loaded the machine
        while not _all_matched(nodes) and time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:  # discovery of every pair, as the real simulator's start settle
            executor.spin_once(timeout_sec=0.05)
        chunks = WallChunkSpinner(executor, sim, SPIN_CHUNK_S)  # the executor's own loop, as the stack spins
        with long_lived_frozen():  # and its heap out of the full collections, as the stack's
            start = time.perf_counter()
            sim.publish_step()
            while not sim.finished:
                chunks.spin_chunk()
                if time.perf_counter() - start > 600:
                    raise RuntimeError(f"the ceiling ping-pong stalled at step {sim.step}")
            wall = time.perf_counter() - start
        chunks.close()
        end = time.monotonic() + 0.5  # the last command and status reach the recorder (as the stack's end)
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        return {"rtf": duration_s / wall, "received": dict(nodes[0].received)}
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
