"""The gain-scheduled node: :class:`infante_control.scheduled.autopilot.GsAutopilot` behind the shared shell.

Parameters: ``bank_file`` (empty = the package's ``config/gs_bank.json``), ``params_file``
(plant; empty = the package's), ``sample_time_s``, ``initial_speed_mps``. A bank designed for
another plant is refused at start with both plant hashes named.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from infante_core.ranges import SPEED_MPS
from rclpy.node import Node

from infante_control.nodes.autopilot_node import AutopilotNode
from infante_control.scheduled.autopilot import GsAutopilot
from infante_control.scheduled.bank import load_bank
from infante_ros.parameters import float_range, load_from_parameter, text
from infante_ros.spin import spin_node
from infante_sim.params import load_parameters


def make_gs_autopilot(node: Node) -> Callable[[], GsAutopilot]:
    """Declare the gain-scheduled controller's parameters on ``node``; a builder of its core (each call a new one)."""
    node.declare_parameter("bank_file", "", text("controller bank JSON; empty = the package's"))
    node.declare_parameter("params_file", "", text("plant parameter YAML; empty = the package's"))
    node.declare_parameter("sample_time_s", 0.1, float_range("control period [s]", 0.01, 1.0))
    node.declare_parameter("initial_speed_mps", 2.0, float_range("initial scheduled speed [m/s]", SPEED_MPS))
    g = node.get_parameter
    params = load_from_parameter(node, "params_file", load_parameters)
    bank = load_from_parameter(node, "bank_file", lambda path: load_bank(path, params=params))
    sample_time, speed = g("sample_time_s").value, g("initial_speed_mps").value
    return lambda: GsAutopilot(params, bank, sample_time, speed)


class GsNode(AutopilotNode):
    """The gain-scheduled H-infinity controller node."""

    def __init__(self, **kwargs):
        super().__init__("infante_gs", make_gs_autopilot, **kwargs)


def main(args=None) -> int:
    """Run the node until Ctrl-C or SIGTERM."""
    return spin_node(GsNode, args)


if __name__ == "__main__":
    sys.exit(main())
