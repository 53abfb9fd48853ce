"""The MPC node: :class:`infante_control.mpc.autopilot.MpcAutopilot` behind the shared shell.

Parameters: ``preset`` ('tuned' or 'seed'), ``presets_file`` (YAML; empty = the package's),
``params_file`` (plant parameters; empty = the package's), ``initial_speed_mps``,
``prediction_period_s`` (how often the predicted path is published, sim time; 0: never), plus
the shell's ``wait_for_setpoint`` and ``odometry_timeout_s``.

Publishes, besides the command and the status, ``/infante/mpc_prediction``: where the plans
take the vehicle over the depth loop's horizon (nav_msgs/Path in ``odom``, ENU), for viewers.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from infante_core.ranges import SPEED_MPS
from nav_msgs.msg import Path
from rclpy.node import Node

from infante_control.mpc.autopilot import MpcAutopilot, load_preset
from infante_control.nodes.autopilot_node import AutopilotNode
from infante_ros import topics
from infante_ros.control_messages import path_encoder, path_message
from infante_ros.parameters import float_range, load_from_parameter, text
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_sim.params import load_parameters


def make_mpc_autopilot(node: Node) -> Callable[[], MpcAutopilot]:
    """Declare the MPC's parameters on ``node``; a builder of its core (each call a new one)."""
    node.declare_parameter("preset", "tuned", text("MPC preset: 'tuned' (default) or 'seed' (the paper's)"))
    node.declare_parameter("presets_file", "", text("MPC presets YAML; empty = the package's"))
    node.declare_parameter("params_file", "", text("plant parameter YAML; empty = the package's"))
    node.declare_parameter("initial_speed_mps", 2.0, float_range("speed of the first model [m/s]", SPEED_MPS))
    g = node.get_parameter
    preset = load_from_parameter(node, "presets_file", lambda path: load_preset(g("preset").value, path))
    params = load_from_parameter(node, "params_file", load_parameters)
    speed = g("initial_speed_mps").value
    return lambda: MpcAutopilot(params, preset, speed)


class MpcNode(AutopilotNode):
    """The constrained MPC controller node."""

    def __init__(self, **kwargs):
        super().__init__("infante_mpc", make_mpc_autopilot, **kwargs)
        self.declare_parameter("prediction_period_s", 1.0, float_range(
            "sim time between predicted paths on /infante/mpc_prediction (0: none) [s]", 0.0, 3600.0))
        self.prediction_period_s = self.get_parameter("prediction_period_s").value
        self.pub_prediction = self.create_publisher(Path, self._name(topics.MPC_PREDICTION),
                                                    qos_from_spec(topics.MPC_PREDICTION))
        self._next_prediction_s = 0.0
        self._path_cdr = path_encoder(self.vehicle)

    def _after_step(self, meas) -> None:
        if not self.prediction_period_s or meas.time < self._next_prediction_s - 1e-9:
            return
        self._next_prediction_s = meas.time + self.prediction_period_s
        plan = self.autopilot.predicted_path(meas)
        if plan:  # each pose stamped with its time along the horizon
            self.pub_prediction.publish(path_message(self._path_cdr, meas.time, [(n, e, d) for _, n, e, d in plan],
                                                     [meas.time + ahead for ahead, _, _, _ in plan]))


def main(args=None) -> int:
    """Run the node until Ctrl-C or SIGTERM."""
    return spin_node(MpcNode, args)


if __name__ == "__main__":
    sys.exit(main())
