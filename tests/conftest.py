"""Shared fixtures: each ROS test owns its context, on a private DDS domain, localhost only."""

from __future__ import annotations

import os

import pytest

from infante_ros.discovery import localhost_only  # noqa: E402

localhost_only()  # every socket on the loopback (make test has it from scripts/env.sh already)


@pytest.fixture(scope="session")
def domain_id() -> int:
    """The DDS domain of this test run (of this pytest-xdist worker): ``ROS_DOMAIN_ID`` when set, else
    one on which no other ROS node is seen, claimed for the worker's life (probed once per worker; a
    worker's tests are sequential and tear down their nodes, so they share it).

    With ``ROS_DOMAIN_ID`` set and several workers, the first worker (gw0) runs on it and every other
    worker takes a free domain of its own, which its processes inherit: two workers on one domain
    would hear each other's nodes. ``make test PYTEST_ARGS="-n 0"`` keeps the whole run on the one given.
    """
    from infante_ros.discovery import pick_domain

    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if os.environ.get("ROS_DOMAIN_ID", "").strip() and worker not in ("", "gw0"):
        del os.environ["ROS_DOMAIN_ID"]
        domain = pick_domain()
        os.environ["ROS_DOMAIN_ID"] = str(domain)
    else:
        domain = pick_domain()
    return domain


def claim_args(domain_id: int) -> tuple[list[str], tuple[int, ...]]:
    """(``--domain-lock-fd N`` for a script, the descriptors to pass it): this run's claim on its domain.

    A script started with them knows the domain was looked at and is held (start_node.py, run_mission.py),
    and skips its own look for a second stack (4 s). Empty when this process holds no claim (a given
    ROS_DOMAIN_ID that another process holds).
    """
    from infante_ros.discovery import claim_fd

    fd = claim_fd(domain_id)
    return (["--domain-lock-fd", str(fd)], (fd,)) if fd is not None else ([], ())


class RosHarness:
    """A context, an executor on it, and helpers to spin until a condition holds."""

    def __init__(self, domain_id: int):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.domain_id = domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []

    def add(self, node):
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, condition, timeout: float = 10.0) -> bool:
        import time

        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def close(self):
        import rclpy

        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros(domain_id):
    """A RosHarness on this run's domain; torn down even when the test fails."""
    harness = RosHarness(domain_id)
    try:
        yield harness
    finally:
        harness.close()


# ---------------------------------------------------------------- the fast tier (make test-fast)
#: Each test's measured wall time [s] (setup + call + teardown) on a fresh clone, written by
#: scripts/test_durations.py from a ``make test PYTEST_ARGS=--durations=0`` log.
DURATIONS_FILE = os.path.join(os.path.dirname(__file__), "durations.json")
#: The fast tier leaves out every test that took longer than this [s] when it was measured.
FAST_TIER_LIMIT_S = 5.0


def pytest_addoption(parser):
    parser.addoption("--fast", action="store_true",
                     help=f"the edit loop's tier: leave out the tests marked slow and every test measured over "
                          f"{FAST_TIER_LIMIT_S:g} s (tests/durations.json); a test not measured yet runs")


def pytest_collection_modifyitems(config, items):
    if not config.getoption("--fast"):
        return
    import json

    try:
        with open(DURATIONS_FILE, encoding="utf-8") as f:
            seconds = json.load(f)["seconds"]
    except (OSError, ValueError, KeyError):
        seconds = {}
    keep, drop = [], []
    for item in items:
        slow = item.get_closest_marker("slow") is not None or seconds.get(item.nodeid, 0.0) > FAST_TIER_LIMIT_S
        (drop if slow else keep).append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep
