"""Which vehicle a node belongs to, from its ROS namespace (:func:`infante_ros.topics.vehicle_of`)."""

from __future__ import annotations

from infante_core.errors import InputError

from infante_ros import topics


def vehicle_of(node) -> str:
    """'' for a node of the default vehicle (root namespace), else its namespace (``/infante_1``).

    A namespace that is not a vehicle's is an InputError naming it (one line at start-up).
    """
    try:
        return topics.vehicle_of(node.get_namespace())
    except ValueError as exc:
        raise InputError(f"--ros-args -r __ns:={node.get_namespace()}: {exc}") from None


def topic_name(spec: topics.TopicSpec, vehicle: str) -> str:
    """The name of stack topic ``spec`` for ``vehicle`` (:func:`infante_ros.topics.resolve`)."""
    return topics.resolve(spec.name, vehicle)
