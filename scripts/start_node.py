#!/usr/bin/env python3
"""Start one INFANTE node in this process (there is no launch system).

  start_node.py sim --param mode:=paced --param real_time_factor:=1.0
  start_node.py mpc --params-file my_mpc.yaml
  start_node.py recorder --param bag:=out/my_bag
Nodes: sim, mpc, gs, guidance, recorder, open_loop (fixed command), live (the Foxglove live view).
Every node runs with use_sim_time except the simulator, which owns /clock. Discovery is
localhost-only unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise; --domain-id picks a ROS_DOMAIN_ID.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import configure_ros_environment  # noqa: E402

NODES = {
    "sim": "infante_sim.sim_node",
    "mpc": "infante_control.nodes.mpc_node",
    "gs": "infante_control.nodes.gs_node",
    "guidance": "infante_control.nodes.guidance_node",
    "recorder": "infante_bag.recorder_node",
    "open_loop": "infante_control.nodes.open_loop_node",
    "live": "infante_bag.live_view",
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("node", choices=sorted(NODES))
    parser.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                        help="a ROS parameter (repeatable)")
    parser.add_argument("--params-file", metavar="YAML", help="a ROS 2 parameter file")
    parser.add_argument("--domain-id", type=int, default=None)
    args = parser.parse_args(argv)
    configure_ros_environment(args.domain_id)
    ros_args = ["--ros-args"]
    if args.node != "sim":
        ros_args += ["-p", "use_sim_time:=true"]
    for item in args.param:
        if ":=" not in item:
            parser.error(f"--param must look like NAME:=VALUE, got {item!r}")
        ros_args += ["-p", item]
    if args.params_file:
        ros_args += ["--params-file", args.params_file]
    module = importlib.import_module(NODES[args.node])
    return int(module.main(args=[sys.argv[0], *ros_args]) or 0)


if __name__ == "__main__":
    sys.exit(main())
