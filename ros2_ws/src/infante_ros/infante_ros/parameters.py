"""Parameter descriptors with type, unit and range, shared by every node.

rclpy rejects a value of the wrong type or outside a declared range at set time. Every
descriptor is ``read_only`` unless the node applies changes live (the guidance node does,
through its core's own validation, as ros-controls' ``PidROS`` does): a parameter that is read
once must not let ``ros2 param set`` report a success that changes nothing. Bounds of physical
quantities come from :mod:`infante_ros.ranges`.
"""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from infante_ros.ranges import Range


def float_range(description: str, low: float | Range | None = None, high: float | None = None,
                read_only: bool = True) -> ParameterDescriptor:
    """A double parameter; ``low`` may be a :class:`~infante_ros.ranges.Range` (then no ``high``)."""
    if isinstance(low, Range):
        low, high = low
    d = ParameterDescriptor(description=description, type=ParameterType.PARAMETER_DOUBLE, read_only=read_only)
    if low is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    return d


def int_range(description: str, low: int, high: int, read_only: bool = True) -> ParameterDescriptor:
    """An integer parameter within ``[low, high]``."""
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_INTEGER, read_only=read_only,
                               integer_range=[IntegerRange(from_value=low, to_value=high, step=1)])


def text(description: str, read_only: bool = True) -> ParameterDescriptor:
    """A string parameter."""
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_STRING, read_only=read_only)


def flag(description: str, read_only: bool = True) -> ParameterDescriptor:
    """A boolean parameter."""
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_BOOL, read_only=read_only)


def float_list(description: str, read_only: bool = True) -> ParameterDescriptor:
    """A list-of-doubles parameter."""
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                               read_only=read_only)


def string_list(description: str, read_only: bool = True) -> ParameterDescriptor:
    """A list-of-strings parameter."""
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_STRING_ARRAY,
                               read_only=read_only)
