"""Parameter descriptors with units and ranges, shared by every node (rclpy rejects a value
outside a declared range at set time)."""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType


def float_range(description: str, low: float | None = None, high: float | None = None) -> ParameterDescriptor:
    d = ParameterDescriptor(description=description, type=ParameterType.PARAMETER_DOUBLE)
    if low is not None:
        d.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    return d


def int_range(description: str, low: int, high: int) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_INTEGER,
                               integer_range=[IntegerRange(from_value=low, to_value=high, step=1)])


def text(description: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_STRING)


def flag(description: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_BOOL)


def float_list(description: str) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, type=ParameterType.PARAMETER_DOUBLE_ARRAY)
