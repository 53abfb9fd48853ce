"""Shared fixtures: each ROS test owns its context, on a private DDS domain, localhost only."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture(scope="session")
def domain_id() -> int:
    """The DDS domain of this test run: ``ROS_DOMAIN_ID`` when set, else one on which no other
    ROS node is seen (probed once per run; the tests of one run are sequential and tear down
    their nodes, so they share it)."""
    from infante_ros.discovery import pick_domain

    domain = pick_domain()
    # this run probed the domain: node processes the tests start need not look for a second stack
    # there (4 s each); the test of that look removes the variable
    os.environ["INFANTE_DOMAIN_CHECKED"] = str(domain)
    return domain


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
