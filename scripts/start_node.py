#!/usr/bin/env python3
"""Start one INFANTE node in this process (there is no launch system).

  start_node.py sim --param mode:=paced --param real_time_factor:=1.0
  start_node.py mpc --params-file my_mpc.yaml
  start_node.py recorder --param bag:=out/my_bag
  start_node.py sim --namespace /infante_1          (or: start_node.py sim --ros-args -r __ns:=/infante_1)
Nodes: sim, mpc, gs, guidance, recorder, open_loop (fixed command), live (the Foxglove live view).
Every node runs with use_sim_time except the simulator, which owns /clock. Discovery is
localhost-only unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise; --domain-id picks a ROS_DOMAIN_ID.
A node whose name already runs on the domain (a second stack) is refused before it joins: the
run that is there goes on undisturbed. (``run_mission.py --processes`` hands its nodes its claim
on the domain, an inherited descriptor of the domain's lock file, with ``--domain-lock-fd``: a
node that holds its run's claim need not look. Nothing else switches the look off.)
A namespace makes the node one vehicle's of a fleet: its topics /infante_1/..., its frames
infante_1/odom and infante_1/base_link under a shared map; /clock and /tf are shared. Arguments after
--ros-args go to the node as they are (remappings, parameters, __ns).
Ctrl-C at any moment, SIGTERM, or the death of the process that started it: the node ends.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import importlib
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, configure_ros_environment  # noqa: E402

NODES = {
    "sim": "infante_sim.sim_node",
    "mpc": "infante_control.nodes.mpc_node",
    "gs": "infante_control.nodes.gs_node",
    "guidance": "infante_control.nodes.guidance_node",
    "recorder": "infante_bag.recorder_node",
    "open_loop": "infante_control.nodes.open_loop_node",
    "live": "infante_bag.live_view",
    "nav": "infante_nav.nav_node",
}
#: The ROS name each node takes (one of each per stack).
NODE_NAMES = {"sim": "infante_sim", "mpc": "infante_mpc", "gs": "infante_gs", "guidance": "infante_guidance",
              "recorder": "infante_recorder", "open_loop": "infante_open_loop", "live": "infante_live_view",
              "nav": "infante_nav"}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("node", choices=sorted(NODES))
    parser.add_argument("--param", action="append", default=[], metavar="NAME:=VALUE",
                        help="a ROS parameter (repeatable)")
    parser.add_argument("--params-file", metavar="YAML", help="a ROS 2 parameter file")
    parser.add_argument("--domain-id", default=None, help="ROS_DOMAIN_ID (0..232)")
    parser.add_argument("--namespace", default=None, metavar="NS",
                        help="the vehicle's namespace, e.g. /infante_1 (as --ros-args -r __ns:=/infante_1)")
    parser.add_argument("--domain-lock-fd", type=int, default=None, help=argparse.SUPPRESS)  # run_mission.py's
    argv = list(sys.argv[1:] if argv is None else argv)
    passed = argv[argv.index("--ros-args") + 1:] if "--ros-args" in argv else []  # verbatim to the node
    args = parser.parse_args(argv[:len(argv) - len(passed) - (1 if "--ros-args" in argv else 0)])
    configure_ros_environment(args.domain_id)
    namespace = args.namespace
    for i, item in enumerate(passed):  # a namespace given the ROS way
        if item in ("-r", "--remap") and i + 1 < len(passed) and passed[i + 1].startswith("__ns:="):
            namespace = passed[i + 1].split(":=", 1)[1]
    from infante_ros.topics import vehicle_of

    try:
        vehicle_of(namespace or "/")
    except ValueError as exc:
        parser.error(f"--namespace: {exc}")
    ros_args = ["--ros-args"]
    if args.namespace:
        ros_args += ["-r", f"__ns:={args.namespace}"]
    if args.node != "sim":
        ros_args += ["-p", "use_sim_time:=true"]
    for item in args.param:
        if ":=" not in item:
            parser.error(f"--param must look like NAME:=VALUE, got {item!r}")
        ros_args += ["-p", item]
    if args.params_file:
        ros_args += ["--params-file", args.params_file]
    ros_args += passed
    domain = int(os.environ.get("ROS_DOMAIN_ID", "").strip() or "0")  # (checked by configure_ros_environment)
    from infante_ros.discovery import holds_claim, stack_on

    if args.domain_lock_fd is None or not holds_claim(args.domain_lock_fd, domain):
        name = NODE_NAMES[args.node]
        full = f"{(namespace or '').rstrip('/')}/{name}"
        if full in stack_on(domain, want=full):
            print(f"start_node.py: DDS domain {domain} is taken: a node '{full}' already runs there (another "
                  "stack); choose another --domain-id or --namespace", file=sys.stderr)
            return 2
    module = importlib.import_module(NODES[args.node])
    return int(module.main(args=[sys.argv[0], *ros_args]) or 0)


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
