"""Parameter descriptors with type, unit and range, shared by every node.

rclpy rejects a value of the wrong type or outside a declared range at set time. Every
descriptor is ``read_only`` unless the node applies changes live (the guidance node does,
through its core's own validation, as ros-controls' ``PidROS`` does): a parameter that is read
once must not let ``ros2 param set`` report a success that changes nothing. Bounds of physical
quantities come from :mod:`infante_core.ranges`.
"""

from __future__ import annotations

from collections.abc import Iterable

from infante_core.errors import InputError
from infante_core.ranges import Range
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult


def float_range(description: str, low: float | Range | None = None, high: float | None = None,
                read_only: bool = True) -> ParameterDescriptor:
    """A double parameter; ``low`` may be a :class:`~infante_core.ranges.Range` (then no ``high``)."""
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


def guard_parameters(node, live: Iterable[str] = ()) -> None:
    """Make every parameter of a running ``node`` read-only but those in ``live``.

    Call it at the end of the node's constructor. Declarations still pass (a parameter the
    node does not have yet); a change of any other parameter, ``use_sim_time`` included (rclpy
    declares it writable), is refused over the parameter service with the reason. Every
    attempt on a parameter that is not live is logged (rclpy's own read-only refusals too: a
    pre-set callback sees each request first), and every change of a live one is logged with its
    old and new value once the node's own callbacks have accepted it. rclpy does not tell a
    parameter callback who called the service, so the log cannot name the caller; ``ros2 param
    set`` and any other node on the domain look alike. rclpy runs the callback registered last
    first, so the guard refuses before a node's own callback acts on a change.
    """
    live = frozenset(live)
    logger = node.get_logger()
    before: dict[str, object] = {}

    def locked(changes) -> list[str]:
        return [p.name for p in changes if node.has_parameter(p.name) and p.name not in live]

    def notice(changes):
        refused = locked(changes)
        if refused:
            logger.warning(f"refused a parameter change over the parameter service: {refused} of "
                           f"{node.get_name()} are read-only while it runs"
                           + (f" (live: {sorted(live)})" if live else " (no parameter is live)"))
        before.update({p.name: node.get_parameter(p.name).value for p in changes if node.has_parameter(p.name)})
        return changes

    def guard(changes) -> SetParametersResult:
        refused = locked(changes)
        if refused:
            reason = (f"parameter(s) {refused} of {node.get_name()} are read-only while it runs"
                      + (f" (live: {sorted(live)})" if live else " (no parameter is live)"))
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def applied(changes) -> None:
        for p in changes:
            if p.name in before:
                logger.warning(f"live parameter {p.name}: {before.pop(p.name)!r} -> {p.value!r} "
                               "(set over the parameter service)")

    node.add_pre_set_parameters_callback(notice)
    node.add_on_set_parameters_callback(guard)
    node.add_post_set_parameters_callback(applied)


def load_from_parameter(node, name: str, loader):
    """``loader(path)`` for the file a string parameter names (empty: ``loader(None)``, the package's).

    A file that is missing, a directory, unreadable or not YAML becomes a ValueError naming the parameter
    and the value, so the node exits with one line, not a traceback.
    """
    import yaml

    path = node.get_parameter(name).value or None
    try:
        return loader(path)
    except OSError as exc:
        raise InputError(f"parameter '{name}' = {path!r}: {exc.strerror or exc}") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:  # not YAML (or not text) at all
        raise InputError(f"parameter '{name}' = {path!r}: not a readable YAML file ({' '.join(str(exc).split())})"
                         ) from None
