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


def vehicles_specs(specs, vehicles: list[str], own: str) -> list:
    """``specs`` (stack topics) for each of ``vehicles`` (namespaces; none given: ``own``), the shared ones once.

    What a recorder or a live view of a fleet takes (its parameter ``vehicles``); a name that is not a
    vehicle's namespace is an InputError naming it.
    """
    import dataclasses

    vehicles = [v for v in vehicles if v] or [own]
    for v in vehicles:
        if v and topics.vehicle_of(v) != v:
            raise InputError(f"parameter 'vehicles': {v!r} is not a vehicle namespace (like /infante_1)")
    resolved = {topics.resolve(spec.name, v): spec for v in vehicles for spec in specs}
    return [dataclasses.replace(spec, name=name) for name, spec in resolved.items()]
