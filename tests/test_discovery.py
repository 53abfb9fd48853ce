"""The run's DDS domain: the user's ROS_DOMAIN_ID, or one on which no other node is seen."""

from __future__ import annotations

import random

import pytest

from infante_ros import discovery


def test_ros_domain_id_is_honoured(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert discovery.pick_domain() == 42
    monkeypatch.setenv("ROS_DOMAIN_ID", "forty")
    with pytest.raises(ValueError, match="ROS_DOMAIN_ID.*'forty'"):
        discovery.pick_domain()


def test_a_domain_with_another_node_on_it_is_passed_over(ros, monkeypatch):
    """``ros`` holds a node on this run's domain; with only that domain and one more to choose
    from, the probe must take the other one."""
    from rclpy.node import Node

    ros.add(Node("someone_else", context=ros.context))
    busy = ros.domain_id
    free = next(d for d in discovery.DOMAIN_RANGE if d != busy and not discovery.other_nodes_on(d))
    ros.spin_until(lambda: False, 0.2)
    assert any("/someone_else" in discovery.other_nodes_on(busy, wait_s=1.5) for _ in range(3))
    monkeypatch.delenv("ROS_DOMAIN_ID", raising=False)
    monkeypatch.setattr(discovery, "DOMAIN_RANGE", [busy, free])
    # whichever order the candidates come in (discovery on a loaded machine can take seconds)
    orders = {seed: random.Random(seed).sample([busy, free], 2)[0] for seed in range(6)}
    for seed in {orders[s]: s for s in orders}.values():
        assert discovery.pick_domain(wait_s=3.0, seed=seed) == free
    monkeypatch.setattr(discovery, "DOMAIN_RANGE", [busy])
    with pytest.raises(RuntimeError, match="no free DDS domain"):
        discovery.pick_domain(wait_s=3.0)
