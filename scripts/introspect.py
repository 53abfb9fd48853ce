#!/usr/bin/env python3
"""Look inside a running stack, as the ros2 command line does (there is no ros2 CLI on PyPI).

  introspect.py [--domain-id N] topics              ros2 topic list -t, with each topic's publishers and subscribers
  introspect.py [--domain-id N] echo TOPIC          ros2 topic echo TOPIC  (--count N, --timeout S)
  introspect.py [--domain-id N] hz TOPIC            ros2 topic hz TOPIC: the rate in wall time and in sim time
  introspect.py [--domain-id N] nodes               ros2 node list
  introspect.py [--domain-id N] graph               every node, what it publishes and subscribes, with the QoS
                                                    (ros2 topic info -v on every topic, by node)
  introspect.py [--domain-id N] params NODE [NAME]  ros2 param dump NODE / ros2 param get NODE NAME (YAML)

A run prints its DDS domain ("DDS domain 17"): pass it as --domain-id (or set ROS_DOMAIN_ID).
Discovery stays on the loopback unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise, and this
script only reads: it publishes nothing and sets no parameter, so a guarded stack goes on
undisturbed. It waits --wait seconds (default 2) for discovery before it reads the graph (8 s
more while it has found no node at all); echo,
hz and params wait up to their --timeout for the topic or the node to appear.

Exit status: 0 done; 1 nothing answered (no such topic, no message within --timeout, no such
node); 2 bad arguments; 130 Ctrl-C.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import importlib
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, configure_ros_environment, exit_with, number  # noqa: E402

PROG = "introspect.py"
#: Wall time [s] discovery is given beyond --wait while it has found no other node.
EMPTY_DOMAIN_WAIT_S = 8.0


class NothingAnswered(Exception):
    """No such topic or node, or no message in time: one line, exit 1."""


def message_class(type_name: str):
    """The Python class of a ROS type name ``pkg/msg/Type``."""
    package, _, name = type_name.replace("/msg/", "/").partition("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def to_plain(message):
    """A ROS message as plain Python (dicts, lists, numbers, strings), for YAML."""
    if hasattr(message, "get_fields_and_field_types"):
        return {field: to_plain(getattr(message, field)) for field in message.get_fields_and_field_types()}
    if isinstance(message, (list, tuple)) or type(message).__name__ in ("ndarray", "array"):
        return [to_plain(v) for v in message]
    if isinstance(message, bytes):
        return list(message)
    if hasattr(message, "item"):  # a numpy scalar
        return message.item()
    return message


def stamp_s(message) -> float | None:
    """The message's own time [s of sim time]: its header stamp, or a /clock's clock; else None."""
    stamp = getattr(getattr(message, "header", None), "stamp", None) or getattr(message, "clock", None)
    return None if stamp is None else stamp.sec + stamp.nanosec * 1e-9


def _qos_text(qos) -> str:
    """Reliability and durability (what discovery carries; a remote endpoint's history depth it does not)."""
    text = f"{qos.reliability.name.lower()}, {qos.durability.name.lower()}"
    if qos.history.name.lower() not in ("unknown", "system_default"):
        text += f", {qos.history.name.lower()}" + (f" {qos.depth}" if qos.history.name.lower() == "keep_last" else "")
    return text


def _node_name(name: str, namespace: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


def _spin_for(node, seconds: float) -> None:
    import rclpy

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=min(0.1, max(0.0, end - time.monotonic())))


def _own(node) -> str:
    return _node_name(node.get_name(), node.get_namespace())


def _domain() -> str:
    return os.environ.get("ROS_DOMAIN_ID", "").strip() or "0"


def _await(node, condition, seconds: float) -> bool:
    """Spin until ``condition()`` holds or ``seconds`` of wall time pass (discovery on a loaded machine is slow)."""
    end = time.monotonic() + seconds
    while not condition():
        if time.monotonic() >= end:
            return False
        _spin_for(node, 0.1)
    return True


def _topic_type(node, topic: str, seconds: float = 0.0) -> str:
    _await(node, lambda: bool(node.get_publishers_info_by_topic(topic)), seconds)
    types = dict(node.get_topic_names_and_types()).get(topic)
    if not types:
        known = sorted(name for name, _ in node.get_topic_names_and_types())
        raise NothingAnswered(f"no topic {topic!r} on DDS domain {_domain()} (topics: {', '.join(known) or 'none'}; "
                              "a run prints its domain: pass --domain-id)")
    return types[0]


def cmd_topics(node, args) -> int:
    topics = sorted(node.get_topic_names_and_types())
    if not topics:
        raise NothingAnswered(f"no topic on DDS domain {_domain()} (a run prints its domain: pass --domain-id)")
    width = max(len(name) for name, _ in topics)
    for name, types in topics:
        pubs = len(node.get_publishers_info_by_topic(name))
        subs = len([i for i in node.get_subscriptions_info_by_topic(name) if _node_name(i.node_name, i.node_namespace)
                    != _own(node)])
        print(f"{name:{width}s}  {', '.join(types):45s} {pubs} publisher(s), {subs} subscriber(s)")
    return 0


def cmd_nodes(node, args) -> int:
    names = sorted(_node_name(n, ns) for n, ns in node.get_node_names_and_namespaces() if (n, ns) !=
                   (node.get_name(), node.get_namespace()))
    if not names:
        raise NothingAnswered(f"no node on DDS domain {_domain()} (a run prints its domain: pass --domain-id)")
    print("\n".join(names))
    return 0


def cmd_graph(node, args) -> int:
    by_node: dict[str, dict[str, list[str]]] = {}
    for topic, types in sorted(node.get_topic_names_and_types()):
        for kind, infos in (("publishes", node.get_publishers_info_by_topic(topic)),
                            ("subscribes", node.get_subscriptions_info_by_topic(topic))):
            for info in infos:
                owner = _node_name(info.node_name, info.node_namespace)
                if owner == _own(node):
                    continue
                by_node.setdefault(owner, {}).setdefault(kind, []).append(
                    f"{topic} [{types[0]}] ({_qos_text(info.qos_profile)})")
    if not by_node:
        raise NothingAnswered(f"no node on DDS domain {_domain()} (a run prints its domain: pass --domain-id)")
    for owner in sorted(by_node):
        print(owner)
        for kind in ("publishes", "subscribes"):
            for line in by_node[owner].get(kind, []):
                print(f"  {kind:10s} {line}")
    return 0


def _subscribe(node, topic: str, callback, history: bool, seconds: float):
    """A subscription that matches the topic's publishers' reliability.

    ``history``: take what a transient-local publisher keeps (echo of a latched topic: the path, the
    frames) when every publisher offers it and the stack declares the topic latched. Otherwise
    volatile: the stack hands its streams transient-local with a deep history (a node that joins
    late gets the backlog), which would be a burst of old messages to an echo and a false rate to hz.
    """
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from infante_ros.topics import BY_NAME

    cls = message_class(_topic_type(node, topic, seconds))
    pubs = node.get_publishers_info_by_topic(topic)
    if not pubs:
        raise NothingAnswered(f"topic {topic!r} has no publisher on DDS domain {_domain()}")
    reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
    latched = history and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs) and \
        (topic not in BY_NAME or BY_NAME[topic].latched)
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
    return node.create_subscription(cls, topic, callback, qos)


def cmd_echo(node, args) -> int:
    import yaml

    got = []
    _subscribe(node, args.topic, got.append, history=True, seconds=args.timeout)
    end = time.monotonic() + args.timeout
    printed = 0
    while printed < args.count and time.monotonic() < end:
        _spin_for(node, 0.05)
        while got and printed < args.count:
            sys.stdout.write(yaml.safe_dump(to_plain(got.pop(0)), sort_keys=False, width=120) + "---\n")
            sys.stdout.flush()
            printed += 1
    if not printed:
        raise NothingAnswered(f"no message on {args.topic!r} within {args.timeout:g} s of wall time")
    return 0


def rates(wall_s: list[float], sim_s: list[float | None]) -> dict:
    """The rate of arrivals [Hz] over wall time, and over the messages' own (sim) time when they carry one.

    >>> r = rates([0.0, 0.5, 1.0, 1.5], [0.0, 0.01, 0.02, 0.03])
    >>> round(r["wall_hz"], 3), round(r["sim_hz"], 3), r["messages"]
    (2.0, 100.0, 4)
    """
    out = {"messages": len(wall_s), "wall_hz": math.nan, "sim_hz": math.nan, "min_period_s": math.nan,
           "max_period_s": math.nan}
    if len(wall_s) >= 2:
        periods = [b - a for a, b in zip(wall_s, wall_s[1:])]
        out.update(wall_hz=(len(wall_s) - 1) / (wall_s[-1] - wall_s[0]) if wall_s[-1] > wall_s[0] else math.inf,
                   min_period_s=min(periods), max_period_s=max(periods))
    stamped = [s for s in sim_s if s is not None]
    if len(stamped) >= 2 and stamped[-1] > stamped[0]:
        out["sim_hz"] = (len(stamped) - 1) / (stamped[-1] - stamped[0])
    return out


def cmd_hz(node, args) -> int:
    wall, sim = [], []

    def arrived(message) -> None:
        wall.append(time.monotonic())
        sim.append(stamp_s(message))

    _subscribe(node, args.topic, arrived, history=False, seconds=args.timeout)
    end = time.monotonic() + args.timeout
    next_print, printed_at = time.monotonic() + 1.0, 0
    while time.monotonic() < end and len(wall) < args.window:
        _spin_for(node, 0.05)
        if time.monotonic() >= next_print and len(wall) >= 2:
            _print_rates(rates(wall[-args.window:], sim[-args.window:]))
            next_print, printed_at = next_print + 1.0, len(wall)
    if len(wall) < 2:
        raise NothingAnswered(f"{len(wall)} message(s) on {args.topic!r} within {args.timeout:g} s of wall time: "
                              "no rate")
    if len(wall) != printed_at:
        _print_rates(rates(wall[-args.window:], sim[-args.window:]))
    return 0


def _print_rates(r: dict) -> None:
    sim = f", {r['sim_hz']:.2f} Hz of sim time (its stamps)" if math.isfinite(r["sim_hz"]) else ""
    print(f"average rate: {r['wall_hz']:.2f} Hz of wall time{sim}; period min {r['min_period_s']:.4f} s, "
          f"max {r['max_period_s']:.4f} s of wall time; {r['messages']} messages", flush=True)


def cmd_params(node, args) -> int:
    import rclpy
    import yaml
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    target = args.node if args.node.startswith("/") else f"/{args.node}"
    def known() -> set[str]:
        return {_node_name(n, ns) for n, ns in node.get_node_names_and_namespaces()}

    if not _await(node, lambda: target in known(), args.timeout):
        raise NothingAnswered(f"no node {target!r} on DDS domain {_domain()} (nodes: "
                              f"{', '.join(sorted(known() - {_own(node)})) or 'none'})")
    client = AsyncParameterClient(node, target)
    if not client.wait_for_services(timeout_sec=args.timeout):
        raise NothingAnswered(f"node {target!r} answers no parameter service within {args.timeout:g} s")

    def wait(future):
        rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
        if not future.done() or future.result() is None:
            raise NothingAnswered(f"node {target!r} did not answer within {args.timeout:g} s")
        return future.result()

    names = args.names or sorted(wait(client.list_parameters()).result.names)
    values = wait(client.get_parameters(names)).values
    params = {n: parameter_value_to_python(v) for n, v in zip(names, values) if v.type != 0}  # 0: PARAMETER_NOT_SET
    missing = [n for n in names if n not in params]
    if args.names and missing:
        raise NothingAnswered(f"node {target!r} has no parameter {', '.join(map(repr, missing))}")
    params = {n: list(v) if isinstance(v, (list, tuple)) or type(v).__name__ == "array" else v
              for n, v in params.items()}
    if args.names and len(args.names) == 1:
        print(f"{args.names[0]}: {params[args.names[0]]!r}")
    else:
        sys.stdout.write(yaml.safe_dump({target: {"ros__parameters": params}}, sort_keys=False, width=120))
    return 0


def main() -> int:
    parser = ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID of the run (0..232)")
    parser.add_argument("--wait", type=number(0.0, 60.0, unit="s"), default=2.0,
                        help="seconds of discovery before reading the graph (default 2)")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("topics", help="the topics, their types, publishers and subscribers").set_defaults(func=cmd_topics)
    sub.add_parser("nodes", help="the nodes").set_defaults(func=cmd_nodes)
    sub.add_parser("graph", help="every node's publications and subscriptions with their QoS").set_defaults(
        func=cmd_graph)
    p = sub.add_parser("echo", help="print a topic's messages as YAML")
    p.add_argument("topic")
    p.add_argument("--count", type=number(1, 1e9, integer=True), default=1, help="messages to print (default 1)")
    p.add_argument("--timeout", type=number(0.1, 3600.0, unit="s"), default=10.0,
                   help="give up after this many seconds of wall time (default 10)")
    p.set_defaults(func=cmd_echo)
    p = sub.add_parser("hz", help="a topic's rate, in wall time and in sim time")
    p.add_argument("topic")
    p.add_argument("--window", type=number(2, 1e7, integer=True), default=1000,
                   help="messages the rate is taken over, and when to stop (default 1000)")
    p.add_argument("--timeout", type=number(0.1, 3600.0, unit="s"), default=10.0,
                   help="stop after this many seconds of wall time (default 10)")
    p.set_defaults(func=cmd_hz)
    p = sub.add_parser("params", help="a node's parameters (all, or those named) as YAML")
    p.add_argument("node")
    p.add_argument("names", nargs="*")
    p.add_argument("--timeout", type=number(0.1, 600.0, unit="s"), default=10.0,
                   help="wait this long for the node to answer [s of wall time] (default 10)")
    p.set_defaults(func=cmd_params)
    args = parser.parse_args()
    configure_ros_environment(args.domain_id)
    topic = getattr(args, "topic", None)
    if topic is not None and not topic.startswith("/"):
        args.topic = f"/{topic}"

    import rclpy
    from rclpy.executors import ExternalShutdownException

    _early.ready()
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node(f"introspect_{os.getpid()}", start_parameter_services=False)
    try:
        _spin_for(node, args.wait)
        # nobody yet: discovery can take seconds more on a loaded machine (or there is no run on this domain)
        _await(node, lambda: len(node.get_node_names_and_namespaces()) > 1, EMPTY_DOMAIN_WAIT_S)
        return args.func(node, args)
    except NothingAnswered as exc:
        print(f"{PROG} {args.command}: {exc}", file=sys.stderr)
        return 1
    except (ImportError, AttributeError) as exc:  # a type this environment has no Python class for
        print(f"{PROG} {args.command}: cannot load the topic's message type ({exc})", file=sys.stderr)
        return 1
    except ExternalShutdownException:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    exit_with(main)
