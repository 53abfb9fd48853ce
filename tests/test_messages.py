"""Every custom message survives a publish/subscribe trip, in one process and across two."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from infante_msgs import msg as imsg

REPO = Path(__file__).resolve().parent.parent
TYPES = ("ActuatorCommand", "DepthStamped", "GuidanceSetpoint", "ControllerStatus")
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def filled(name: str):
    """A message with a distinct non-default value in every field."""
    msg = getattr(imsg, name)()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 123, 456789
    msg.header.frame_id = "base_link"
    for i, (field, kind) in enumerate(msg.get_fields_and_field_types().items()):
        if field == "header":
            continue
        if kind == "double":
            setattr(msg, field, 1.25 + i * 0.5)
        elif kind in ("int32", "uint32"):
            setattr(msg, field, 7 + i)
        elif kind == "boolean":
            setattr(msg, field, True)
        elif kind == "string":
            setattr(msg, field, f"value-{field}")
        else:
            raise AssertionError(f"test does not know how to fill {name}.{field} of type {kind}")
    return msg


def test_every_field_is_filled_with_a_non_default():
    for name in TYPES:
        assert filled(name) != getattr(imsg, name)()


def _round_trip(ros, sender, receiver, out_topic, in_topic, wait: float):
    """Publish one filled message of every type on out_topic(name); compare what comes back on in_topic(name)."""
    received, pubs = {}, {}
    for name in TYPES:
        cls = getattr(imsg, name)
        pubs[name] = sender.create_publisher(cls, out_topic(name), QOS)
        receiver.create_subscription(cls, in_topic(name), lambda m, n=name: received.setdefault(n, m), QOS)
    assert ros.spin_until(lambda: all(p.get_subscription_count() == 1 for p in pubs.values()), wait)
    ros.spin_until(lambda: False, 0.5)
    for name in TYPES:
        pubs[name].publish(filled(name))
    assert ros.spin_until(lambda: len(received) == len(TYPES), wait), sorted(received)
    for name in TYPES:
        assert received[name] == filled(name), name


def test_round_trip_in_one_process(ros):
    sender = ros.add(Node("sender", context=ros.context))
    receiver = ros.add(Node("receiver", context=ros.context))
    _round_trip(ros, sender, receiver, lambda n: f"/rt/{n}", lambda n: f"/rt/{n}", 10)


def test_round_trip_across_two_processes(ros):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id))
    proc = subprocess.Popen([sys.executable, str(REPO / "scripts" / "echo_messages.py"), "--seconds", "30"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout.readline().strip() == "echo ready"
        node = ros.add(Node("far_sender", context=ros.context))
        _round_trip(ros, node, node, lambda n: f"/roundtrip/{n}", lambda n: f"/roundtrip/{n}/echo", 20)
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.parametrize("name", TYPES)
def test_every_message_is_stamped(name):
    assert "header" in getattr(imsg, name)().get_fields_and_field_types()
