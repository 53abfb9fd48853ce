"""A fixed-command "controller": holds thrust and fin deflections (the seed's Fig. 7 case).

Answers every control instant of the odometry with the same command, so it works with the
simulator in lockstep. Also the trivial controller of the simulator benchmark.
"""

from __future__ import annotations

import functools
import sys

from infante_core.samples import ActuatorSample
from nav_msgs.msg import Odometry
from rclpy.node import Node

from infante_control.common.sampling import SampleClock
from infante_msgs.msg import ActuatorCommand
from infante_ros import topics
from infante_ros.conversions import command_to_ros, time_from_ros, with_vehicle_frames
from infante_ros.parameters import float_range as _range
from infante_ros.parameters import guard_parameters
from infante_ros.publisher_guard import PublisherGuard
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_ros.vehicle import topic_name, vehicle_of


class OpenLoopNode(Node):
    """Publishes one fixed command at every control instant of the odometry."""

    def __init__(self, **kwargs):
        super().__init__("infante_open_loop", **kwargs)
        # its vehicle: the default one (/infante/...) in the root namespace, else its namespace's (/infante_1/...)
        self.vehicle = vehicle_of(self)
        self._name = functools.partial(topic_name, vehicle=self.vehicle)  # a topic spec's name for this vehicle
        self.declare_parameter("period_s", 0.1, _range("command period [s]", 0.001, 10.0))
        self.declare_parameter("bow_plane_rad", 0.0, _range("bow plane [rad]", -1.0, 1.0))
        self.declare_parameter("stern_plane_rad", 0.0, _range("stern plane [rad]", -1.0, 1.0))
        self.declare_parameter("rudder_rad", 0.0, _range("rudder [rad]", -1.0, 1.0))
        self.declare_parameter("thrust_n", 141.6, _range("propeller thrust [N]", -1000.0, 1000.0))
        g = self.get_parameter
        self.command = (g("bow_plane_rad").value, g("stern_plane_rad").value, g("rudder_rad").value,
                        g("thrust_n").value)
        self.clock_ = SampleClock(g("period_s").value)
        self.sent = 0
        self.pub = self.create_publisher(ActuatorCommand, self._name(topics.ACTUATOR_COMMAND),
                                         qos_from_spec(topics.ACTUATOR_COMMAND))
        self.guard = PublisherGuard(self, lambda reason: self.get_logger().error(f"{reason}; the node stops"))
        self.guard.guard_clock()
        self.guard.subscription(Odometry, self._name(topics.ODOMETRY), self._on_odometry,
                                qos_from_spec(topics.ODOMETRY))
        guard_parameters(self)

    @property
    def interference(self) -> str:
        """A second publisher on the odometry ("" while none)."""
        return self.guard.interference

    def _on_odometry(self, msg: Odometry) -> None:
        t = time_from_ros(msg.header.stamp)
        if self.clock_.is_due(t):
            self.pub.publish(with_vehicle_frames(command_to_ros(ActuatorSample(t, *self.command, source="open_loop")),
                                                 self.vehicle))
            self.sent += 1


def main(args=None) -> int:
    """Run the node until Ctrl-C or SIGTERM."""
    return spin_node(OpenLoopNode, args)


if __name__ == "__main__":
    sys.exit(main())
