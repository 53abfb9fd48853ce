"""Which DDS domain to run on: the user's, or one on which nobody else is seen.

Two stacks on one domain corrupt each other's runs (each hears the other's commands). A run
therefore takes ``ROS_DOMAIN_ID`` when the user sets it, and otherwise probes candidate domains
(localhost discovery) and takes the first on which no other ROS node is seen.
"""

from __future__ import annotations

import os
import random
import time

#: Domain ids that work with Fast DDS's default port mapping on one machine (0 is left to users).
DOMAIN_RANGE = range(1, 102)


def other_nodes_on(domain_id: int, wait_s: float = 1.0) -> list[str]:
    """Names of the ROS nodes seen on ``domain_id`` within ``wait_s`` of wall time [s].

    Returns as soon as one is seen. Discovery is not instantaneous (a second on a loaded
    machine): an empty answer means nobody answered within ``wait_s``.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        probe = rclpy.create_node(f"infante_domain_probe_{os.getpid()}", context=context,
                                  enable_rosout=False, start_parameter_services=False)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        seen: set[str] = set()
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            seen.update(f"{ns.rstrip('/')}/{name}" for name, ns in probe.get_node_names_and_namespaces()
                        if name != probe.get_name())
            if seen:
                break
        executor.shutdown()
        probe.destroy_node()
        return sorted(seen)
    finally:
        rclpy.try_shutdown(context=context)


def pick_domain(wait_s: float = 1.0, attempts: int = 20, seed: int | None = None) -> int:
    """``ROS_DOMAIN_ID`` if set, else a random domain of :data:`DOMAIN_RANGE` where no other node is seen.

    Raises
    ------
    RuntimeError
        When every probed domain is busy (``attempts`` of them).
    ValueError
        When ``ROS_DOMAIN_ID`` is set but is not an integer in 0..232.
    """
    given = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if given:
        if not given.isdigit() or not 0 <= int(given) <= 232:
            raise ValueError(f"ROS_DOMAIN_ID must be an integer in 0..232, got {given!r}")
        return int(given)
    rng = random.Random(seed if seed is not None else os.getpid() ^ time.time_ns())
    candidates = rng.sample(list(DOMAIN_RANGE), min(attempts, len(DOMAIN_RANGE)))
    for domain_id in candidates:
        if not other_nodes_on(domain_id, wait_s):
            return domain_id
    raise RuntimeError(f"no free DDS domain among {sorted(candidates)}: other ROS nodes were seen on each; "
                       "set ROS_DOMAIN_ID to choose one")


#: The command topic: one publisher (the controller) and nobody else.
COMMAND_TOPIC = "/infante/actuator_command"


def graph_interference(node) -> str:
    """Why the run ``node`` belongs to cannot be trusted, from the ROS graph; "" when it can.

    Another INFANTE stack on the domain shows as a second node of one of our names (every
    stack node is named ``infante_*``, once per stack); a foreign controller or a hostile
    publisher as a second publisher on the command topic. Domain probes are left out.
    """
    seen = [f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()
            if name.startswith("infante_") and not name.startswith("infante_domain_probe")]
    twice = sorted({n for n in seen if seen.count(n) > 1})
    if twice:
        return f"another INFANTE stack is on this DDS domain (nodes {twice} twice); give each run its own domain"
    publishers = node.get_publishers_info_by_topic(COMMAND_TOPIC)
    if len(publishers) > 1:
        names = sorted(f"{p.node_namespace.rstrip('/')}/{p.node_name}" for p in publishers)
        return f"{len(publishers)} publishers on {COMMAND_TOPIC} ({names}): a second one overrides the controller"
    return ""
