"""Which DDS domain to run on: the user's, or one on which nobody else is seen.

Two stacks on one domain corrupt each other's runs (each hears the other's commands). A run
therefore takes ``ROS_DOMAIN_ID`` when the user sets it, and otherwise probes candidate domains
(localhost discovery) and takes the first on which no other ROS node is seen. A domain taken so
is also claimed with an advisory lock file for as long as the process lives: two runs that
probe at the same moment (two pytest-xdist workers, two users' missions), before either has
a node up, still take different domains.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
import time

from infante_core.errors import InputError

from infante_ros import topics

#: Domain ids a run picks from when it is given none (0 is left to users; up to 101 every id fits
#: Fast DDS's default port mapping with the participants of several runs on one machine).
DOMAIN_RANGE = range(1, 102)
#: Domain ids a user may give (``--domain-id``, ``ROS_DOMAIN_ID``): ROS 2's valid range.
VALID_DOMAINS = range(0, 233)


#: Where a run claims its domain: ``infante-dds-domain-<id>.lock``, flock'ed while the process lives.
LOCK_DIR = tempfile.gettempdir()
#: The lock files this process holds (domain id -> open file descriptor; closed when the process ends).
_CLAIMED: dict[int, int] = {}


#: The Fast DDS profile that puts every socket on the loopback (see its comment).
LOCALHOST_PROFILE = os.path.join(os.path.dirname(os.path.realpath(__file__)), "fastdds_localhost.xml")


def localhost_only(environ=os.environ) -> str:
    """Make "localhost only" mean the loopback in ``environ`` (before any participant is made); what it chose.

    Unless the user asked for more than this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE`` SUBNET or OFF,
    or a Fast DDS profile file of their own), discovery and data stay on 127.0.0.1: the loopback
    profile (:data:`LOCALHOST_PROFILE`) and ``ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT``, so that
    rmw takes the profile as it is. rmw_fastrtps's own LOCALHOST range keeps discovery local but binds
    two sockets per participant on 0.0.0.0 and the machine's address. Returns a short description.
    """
    wanted = environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper() or "LOCALHOST"
    own_profile = environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or environ.get("FASTDDS_DEFAULT_PROFILES_FILE")
    if own_profile and os.path.realpath(own_profile) != LOCALHOST_PROFILE:
        return f"the user's Fast DDS profile {own_profile} (range {wanted})"
    if wanted not in ("LOCALHOST", "SYSTEM_DEFAULT") or (wanted == "SYSTEM_DEFAULT" and not own_profile):
        return f"range {wanted}"
    environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = environ["FASTDDS_DEFAULT_PROFILES_FILE"] = LOCALHOST_PROFILE
    environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"
    return "the loopback only (infante_ros/fastdds_localhost.xml)"


def claim_domain(domain_id: int) -> bool:
    """Take ``domain_id``'s lock file for the life of this process; False when another run holds it.

    An advisory lock (flock): it is released by the kernel when the process ends, however it
    ends, so a killed run leaves nothing to clean up. The descriptor is not inherited by child
    processes (they run on the domain their parent gives them in ``ROS_DOMAIN_ID``). A second
    claim of the same domain in one process is refused too (each lock is its own open file).
    """
    path = lock_path(domain_id)
    try:  # never through a symlink: a link planted in /tmp must not make this process create or open its target
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o666)
    except OSError:  # another user's lock file that this one may not open, or a link: that domain is not ours
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return False
    _CLAIMED[domain_id] = fd
    return True


def lock_path(domain_id: int) -> str:
    """The lock file that claims ``domain_id`` for a run."""
    return os.path.join(LOCK_DIR, f"infante-dds-domain-{domain_id}.lock")


def claim_fd(domain_id: int) -> int | None:
    """The file descriptor of this process's claim on ``domain_id`` (None: it holds none)."""
    return _CLAIMED.get(domain_id)


def holds_claim(fd: int, domain_id: int) -> bool:
    """Whether ``fd`` (inherited from the run that started this process) is that run's claim on ``domain_id``.

    True only for a descriptor of ``domain_id``'s own lock file whose lock this process shares (a
    flock belongs to the open file: a child that inherited the descriptor holds it with its
    parent). A number made up, another file, or a lock held by another run is False. This is how a
    node started by ``run_mission.py`` knows that its run has looked at the domain and holds it,
    where an environment variable anyone can set would not.
    """
    try:
        if not isinstance(fd, int) or fd < 0:
            return False
        held, path = os.fstat(fd), os.stat(lock_path(domain_id), follow_symlinks=False)
        if (held.st_dev, held.st_ino) != (path.st_dev, path.st_ino):
            return False
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # the same open file: succeeds only for its holders
        return True
    except OSError:
        return False


def adopt_claim(fd: int, domain_id: int) -> bool:
    """Take ``fd``, inherited from the run that started this process, as this process's claim on ``domain_id``.

    Only a descriptor :func:`holds_claim` accepts; True then (and :func:`claim_fd` gives it to this
    process's own children).
    """
    if not holds_claim(fd, domain_id):
        return False
    _CLAIMED.setdefault(domain_id, fd)
    return True


def release_domain(domain_id: int) -> None:
    """Give back a domain this process claimed (nothing if it holds none)."""
    fd = _CLAIMED.pop(domain_id, None)
    if fd is not None:
        os.close(fd)


def other_nodes_on(domain_id: int, wait_s: float = 1.0, stack_only: bool = False, want: str = "") -> list[str]:
    """Names of the ROS nodes seen on ``domain_id`` within ``wait_s`` of wall time [s].

    Returns as soon as one is seen (with ``stack_only``, one of the INFANTE stack's; with
    ``want``, the node of that name). Discovery is not instantaneous (a second on a loaded
    machine): an empty answer means nobody answered within ``wait_s``.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    # no rclpy signal handlers: a Ctrl-C during the probe stays the caller's (a KeyboardInterrupt, a flag);
    # no arguments: the caller's command line (a node's --param a:=b) is not the probe's
    rclpy.init(args=[], context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    try:
        probe = rclpy.create_node(f"infante_domain_probe_{os.getpid()}", context=context,
                                  enable_rosout=False, start_parameter_services=False)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(probe)
        seen: set[str] = set()
        deadline = time.monotonic() + wait_s
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            pairs = [(name, ns) for name, ns in probe.get_node_names_and_namespaces() if name != probe.get_name()]
            seen.update(stack_nodes(pairs) if stack_only else (f"{ns.rstrip('/')}/{name}" for name, ns in pairs))
            # want: a node name (any namespace) or a fully qualified one (/infante_1/infante_sim): that one only
            if seen and (not want or any(n == want if want.startswith("/") else n.rsplit("/", 1)[-1] == want
                                         for n in seen)):
                break
        executor.shutdown()
        probe.destroy_node()
        return sorted(seen)
    finally:
        rclpy.try_shutdown(context=context)


def parse_domain(value, name: str = "--domain-id") -> int:
    """A domain id a user gave, as an int in :data:`VALID_DOMAINS`; InputError naming ``name`` and the value.

    Examples
    --------
    >>> parse_domain("150", "ROS_DOMAIN_ID")
    150
    >>> parse_domain("233")
    Traceback (most recent call last):
    ...
    infante_core.errors.InputError: --domain-id must be an integer in 0..232, got '233'
    """
    text = str(value).strip()
    if not text.isdigit() or int(text) not in VALID_DOMAINS:
        raise InputError(f"{name} must be an integer in {VALID_DOMAINS.start}..{VALID_DOMAINS.stop - 1}, "
                         f"got {value!r}")
    return int(text)


def pick_domain(wait_s: float = 1.0, attempts: int = 20, seed: int | None = None) -> int:
    """``ROS_DOMAIN_ID`` if set, else a random domain of :data:`DOMAIN_RANGE` where no other node is seen.

    The domain picked is claimed (:func:`claim_domain`) before it is probed: one that another run
    holds is passed over without a probe.

    Raises
    ------
    RuntimeError
        When every probed domain is busy (``attempts`` of them).
    ValueError
        When ``ROS_DOMAIN_ID`` is set but is not an integer in 0..232.
    """
    given = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if given:
        return parse_domain(given, "ROS_DOMAIN_ID")
    rng = random.Random(seed if seed is not None else os.getpid() ^ time.time_ns())
    candidates = rng.sample(list(DOMAIN_RANGE), min(attempts, len(DOMAIN_RANGE)))
    for domain_id in candidates:
        if not claim_domain(domain_id):
            continue
        if not other_nodes_on(domain_id, wait_s):
            return domain_id
        release_domain(domain_id)  # somebody else's nodes are there: not ours to hold
    raise RuntimeError(f"no free DDS domain among {sorted(candidates)}: other ROS nodes were seen on each; "
                       "set ROS_DOMAIN_ID to choose one")


#: Topics with exactly one publisher in a stack: the controller's command, the guidance's setpoint,
#: and everything the simulator owns (time, the sensors, the measured fins). A second publisher on
#: any of them can steer or blind the vehicle.
SINGLE_PUBLISHER_TOPICS = tuple(spec.name for spec in (
    topics.ACTUATOR_COMMAND, topics.SETPOINT, topics.ACTUATOR_STATE, topics.ODOMETRY, topics.DEPTH,
    topics.WATER_VELOCITY, topics.CLOCK, topics.IMU, topics.DVL, topics.PRESSURE, topics.GNSS, topics.GROUND_TRUTH))


def publisher_names(node, topic: str) -> list[str]:
    """The fully qualified names of the nodes that publish ``topic`` now (from ``node``'s graph), sorted."""
    return sorted(f"{p.node_namespace.rstrip('/')}/{p.node_name}" for p in node.get_publishers_info_by_topic(topic))


#: How :func:`graph_interference`'s reason for a second stack begins.
SECOND_STACK = "another INFANTE stack is on this DDS domain"


def stack_nodes(names_and_namespaces) -> list[str]:
    """The INFANTE stack's node names among ``(name, namespace)`` pairs (domain probes left out)."""
    return [f"{ns.rstrip('/')}/{name}" for name, ns in names_and_namespaces
            if name.startswith("infante_") and not name.startswith("infante_domain_probe")]


def graph_interference(node) -> str:
    """Why the run ``node`` belongs to cannot be trusted, from the ROS graph; "" when it can.

    Another INFANTE stack on the domain shows as a second node of one of our names (every
    stack node is named ``infante_*``, once per stack); a foreign controller, a hostile
    publisher or a second simulator as a second publisher on one of
    :data:`SINGLE_PUBLISHER_TOPICS`, named with its node.
    """
    seen = stack_nodes(node.get_node_names_and_namespaces())
    twice = sorted({n for n in seen if seen.count(n) > 1})
    if twice:
        return f"{SECOND_STACK} (nodes {twice} twice); give each run its own domain"
    from infante_ros.topics import resolve, vehicle_of

    vehicle = vehicle_of(node.get_namespace())  # a fleet's vehicle: its own topics
    for topic in (resolve(name, vehicle) for name in SINGLE_PUBLISHER_TOPICS):
        names = publisher_names(node, topic)
        if len(names) > 1:
            return f"{len(names)} publishers on {topic} ({names}): it has one in a stack; a second one steers " \
                   "or blinds the vehicle"
    return ""


def stack_on(domain_id: int, wait_s: float = 4.0, want: str = "") -> list[str]:
    """The INFANTE stack nodes running on ``domain_id`` (seen within ``wait_s`` of wall time) [names].

    What a script asks before it starts a stack on a domain the user chose: a second stack on a
    taken domain refuses to start, and the first goes on undisturbed. ``wait_s`` is long enough for
    discovery on a loaded machine (a second or more); an empty domain costs all of it.
    """
    return other_nodes_on(domain_id, wait_s, stack_only=True, want=want)
