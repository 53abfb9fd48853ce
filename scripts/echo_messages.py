#!/usr/bin/env python3
"""Echo every INFANTE message type: subscribe /roundtrip/<Type>, republish on /roundtrip/<Type>/echo.

Used by the cross-process round-trip test; also handy to check that two machines or two
shells see each other (`--domain-id`). Exits after ``--seconds`` of wall time.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, configure_ros_environment, exit_with, number  # noqa: E402


def main() -> int:
    parser = ArgumentParser(description=__doc__)
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (0..232)")
    parser.add_argument("--seconds", type=number(0.1, 1e6, unit="s"), default=20.0,
                        help="how long to echo [s of wall time]")
    args = parser.parse_args()
    configure_ros_environment(args.domain_id)

    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from infante_msgs import msg as imsg

    rclpy.init()
    node = rclpy.create_node("infante_echo")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    keep = []
    for name in ("ActuatorCommand", "DepthStamped", "GuidanceSetpoint", "ControllerStatus"):
        cls = getattr(imsg, name)
        pub = node.create_publisher(cls, f"/roundtrip/{name}/echo", qos)
        keep.append(node.create_subscription(cls, f"/roundtrip/{name}", pub.publish, qos))
    print("echo ready", flush=True)
    deadline = time.monotonic() + args.seconds
    try:
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    exit_with(main)
