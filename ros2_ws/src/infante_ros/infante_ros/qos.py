"""rclpy QoS profiles from the stack's topic specs (:mod:`infante_ros.topics`), and back."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from infante_ros.topics import TopicSpec


def qos_from_spec(spec: TopicSpec, depth: int | None = None, any_writer: bool = False) -> QoSProfile:
    """The rclpy QoS profile of a stack topic (``depth`` overrides the spec's).

    ``any_writer``: a reader that matches every writer of the topic, a foreign one offering
    volatile durability too (the recorder and the live view, which must see whoever publishes):
    transient local only for the latched configuration topics (:attr:`TopicSpec.latched`). A
    transient-local reader matches transient-local writers alone.
    """
    transient = spec.durability == "transient_local" and (spec.latched or not any_writer)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth or spec.depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if spec.reliability == "best_effort" else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)
