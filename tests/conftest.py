"""Shared fixtures: each ROS test owns its context, on a private DDS domain, localhost only."""

from __future__ import annotations

import os
import random

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def private_domain_id() -> int:
    """A domain id unlikely to be shared with another test run on this machine (1..101)."""
    return 1 + (os.getpid() * 7919 + random.randrange(1000)) % 101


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
def ros():
    """A RosHarness on a private domain; torn down even when the test fails."""
    harness = RosHarness(private_domain_id())
    try:
        yield harness
    finally:
        harness.close()
