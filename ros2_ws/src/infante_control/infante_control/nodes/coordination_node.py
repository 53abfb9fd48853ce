"""The coordination node: one fleet member's side of the consensus on the path parameters (cooperative path following).

In its vehicle's namespace (``/infante_1``). At every guidance setpoint (sim time t) it takes
the vehicle's coordination parameter gamma = (s - offset_m) / scale from the setpoint's virtual
target ``target_s_m`` [m], asks :class:`infante_control.coordination.consensus.Coordinator` for
the formation's speed of it (v_d less the saturated correction), publishes that on
``formation_speed`` for its guidance, and in its TDMA slot (``slot_offset_s`` + k ``frame_s``)
hands its modem a message on ``coordination/out``. What the acoustic channel delivers comes on
``coordination/in``, each message with the sim time it arrived; a message is taken at the first
setpoint at least one guidance period after its arrival, so what the consensus sees does not
depend on the order in which the middleware hands over messages of one instant (a fleet run in
lockstep repeats to the bit).

Both inputs are held to one publisher (the guidance; the channel), their stamps judged
against the clock; a message from a vehicle that is not a neighbour, or not finite, is refused
and counted (the coordinator's ``refused``).
"""

from __future__ import annotations

import functools
import math
import sys

from infante_core.stamps import RefusalLog, StampGate
from rclpy.node import Node

from infante_control.coordination.consensus import CoordinationMessage, CoordinationSettings, Coordinator
from infante_msgs.msg import CoordinationState, FormationSpeed, GuidanceSetpoint
from infante_ros import topics
from infante_ros.conversions import time_from_ros, time_to_ros
from infante_ros.parameters import flag, float_range, guard_parameters, int_range, text
from infante_ros.publisher_guard import PublisherGuard
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_ros.vehicle import topic_name, vehicle_of


class CoordinationNode(Node):
    """One vehicle's consensus (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("infante_coordination", **kwargs)
        self.vehicle = vehicle_of(self)
        name = functools.partial(topic_name, vehicle=self.vehicle)
        dp = self.declare_parameter
        dp("vehicle_index", 0, int_range("this vehicle's index in the fleet (0-based)", 0, 63))
        dp("neighbours", "", text("the vehicles it hears, comma-separated indices (the graph's row)"))
        dp("scale", 1.0, float_range("its path's length per metre of the formation's reference", 0.01, 100.0))
        dp("offset_m", 0.0, float_range("its place along the reference [m]", -1e6, 1e6))
        dp("formation_speed_mps", 2.0, float_range("v_d, the formation's speed along the reference [m/s]", 0.0, 5.0))
        dp("period_s", 0.1, float_range("the guidance period [s]", 0.01, 10.0))
        dp("frame_s", 4.0, float_range("the TDMA frame [s]", 0.1, 3600.0))
        dp("slot_offset_s", 0.0, float_range("where its slot falls in the frame [s]", 0.0, 3600.0))
        dp("gain_per_s", 0.05, float_range("the consensus gain [1/s]", 1e-6, 10.0))
        dp("max_correction_mps", 0.3, float_range("the speed correction's saturation [m/s]", 1e-6, 2.0))
        dp("event_triggered", False, flag("send only when the neighbours' prediction of it has drifted"))
        dp("event_threshold_m", 0.5, float_range("the event trigger's threshold [m]", 1e-6, 1e3))
        dp("max_silence_s", 30.0, float_range("event-triggered: a heartbeat at least this often [s]", 1.0, 1e4))
        dp("neighbour_timeout_s", 60.0, float_range("a neighbour not heard for this long is dropped [s]", 1.0, 1e5))
        gp = lambda key: self.get_parameter(key).value  # noqa: E731 - local shorthand
        self.index = gp("vehicle_index")
        neighbours = [int(x) for x in gp("neighbours").split(",") if x.strip()] if gp("neighbours").strip() else []
        settings = CoordinationSettings(gp("gain_per_s"), gp("max_correction_mps"), gp("event_triggered"),
                                        gp("event_threshold_m"), gp("max_silence_s"), gp("neighbour_timeout_s"))
        self.coordinator = Coordinator(self.index, neighbours, settings, gp("formation_speed_mps"))
        self.scale, self.offset = gp("scale"), gp("offset_m")
        self.period, self.frame, self.slot = gp("period_s"), gp("frame_s"), gp("slot_offset_s")
        self.pending: list[tuple[float, CoordinationMessage]] = []  # (arrival [s], message), taken a period later
        self.received = 0
        self.rejected_inputs = 0
        self._gates = {"setpoint": StampGate("setpoint"), "coordination": StampGate("coordination message")}
        self._refusal_log = RefusalLog(self.get_logger().warning)
        self.pub_out = self.create_publisher(CoordinationState, name(topics.COORDINATION_OUT),
                                             qos_from_spec(topics.COORDINATION_OUT))
        self.pub_speed = self.create_publisher(FormationSpeed, name(topics.FORMATION_SPEED),
                                               qos_from_spec(topics.FORMATION_SPEED))
        self.guard = PublisherGuard(self, lambda reason: self.get_logger().error(f"{reason}; coordination stops"))
        self.guard.guard_clock()
        self.guard.subscription(GuidanceSetpoint, name(topics.SETPOINT), self._on_setpoint,
                                qos_from_spec(topics.SETPOINT))
        self.guard.subscription(CoordinationState, name(topics.COORDINATION_IN), self._on_delivered,
                                qos_from_spec(topics.COORDINATION_IN))
        guard_parameters(self)

    @property
    def interference(self) -> str:
        """A second publisher on the setpoint or the channel's deliveries ("" while none)."""
        return self.guard.interference

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _slot_due(self, t: float) -> bool:
        """Whether its slot starts within [t, t + period) [s]."""
        k = math.ceil((t - self.slot) / self.frame - 1e-9)
        return self.slot + k * self.frame < t + self.period - 1e-9

    def _on_delivered(self, msg: CoordinationState) -> None:
        sent, arrival = time_from_ros(msg.header.stamp), float(msg.arrival_s)
        if self._gates["coordination"].refuse(arrival, self._now(), self._refusal_log) or not (
                math.isfinite(msg.gamma_m) and math.isfinite(arrival) and arrival >= sent):
            self.rejected_inputs += 1
            return
        self.pending.append((arrival, CoordinationMessage(int(msg.vehicle), float(msg.gamma_m), sent)))
        self.received += 1

    def _on_setpoint(self, msg: GuidanceSetpoint) -> None:
        t = time_from_ros(msg.header.stamp)
        if self._gates["setpoint"].refuse(t, self._now(), self._refusal_log) or not math.isfinite(msg.target_s_m):
            self.rejected_inputs += 1
            return
        ready = [m for arrival, m in self.pending if arrival <= t - self.period + 1e-9]
        self.pending = [(a, m) for a, m in self.pending if a > t - self.period + 1e-9]
        for m in sorted(ready, key=lambda m: (m.stamp_s, m.sender)):
            self.coordinator.receive(m)
        gamma = (msg.target_s_m - self.offset) / self.scale
        if self._slot_due(t):
            out = self.coordinator.to_send(gamma, t)
            if out is not None:
                state = CoordinationState(vehicle=self.index, gamma_m=out.gamma_m, arrival_s=0.0)
                state.header.stamp, state.header.frame_id = msg.header.stamp, "map"
                self.pub_out.publish(state)
        speed = FormationSpeed(speed_mps=self.scale * self.coordinator.speed_reference(gamma, t),
                               disagreement_m=self.coordinator.disagreement(gamma, t))
        speed.header.stamp, speed.header.frame_id = time_to_ros(t), "map"
        self.pub_speed.publish(speed)


def main(args=None) -> int:
    """Run the node until Ctrl-C or SIGTERM."""
    return spin_node(CoordinationNode, args)


if __name__ == "__main__":
    sys.exit(main())
