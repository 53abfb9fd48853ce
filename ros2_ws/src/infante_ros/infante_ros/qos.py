"""rclpy QoS profiles from the stack's topic specs (:mod:`infante_ros.topics`), and back."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from infante_ros.topics import TopicSpec


def qos_from_spec(spec: TopicSpec, depth: int | None = None) -> QoSProfile:
    """The rclpy QoS profile of a stack topic (``depth`` overrides the spec's)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth or spec.depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if spec.reliability == "best_effort" else ReliabilityPolicy.RELIABLE,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE))
