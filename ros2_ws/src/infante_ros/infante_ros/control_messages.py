"""The controllers' and the guidance's messages, pre-serialized: command, status, setpoint, predicted path, LOS target.

Each is built by its conversion (typed, the reference) once per layout, as a
:class:`infante_ros.cdr_templates.CdrTemplate`, and then only its numbers are packed in.
A layout is what its strings, its bools and its length fix: a command per ``source``, a status
per (controller, mode, solver status, fault reason, saturations), a setpoint per depth profile,
a path per number of poses. :class:`PreSerialized` keeps at most ``limit`` layouts; a message
of a layout beyond them (a fault reason with its numbers in it, say) goes out typed, built by
the same conversion. Either is what ``Publisher.publish`` takes.
tests/test_cdr_templates.py holds every one to its conversion.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence

from infante_core.frames import ned_to_enu
from infante_core.samples import ActuatorSample

from infante_ros.cdr_templates import CdrTemplate, stamp_parts
from infante_ros.conversions import (
    command_to_ros,
    path_to_ros,
    setpoint_to_ros,
    status_to_ros,
    target_marker_to_ros,
    time_to_ros,
    with_vehicle_frames,
)

_STAMP = ("header.stamp.sec", "header.stamp.nanosec")


class PreSerialized:
    """One message type's templates by layout key: ``encode(key, *values)`` -> bytes, or None past ``limit`` layouts.

    ``template(key)`` builds the typed message of that layout (any numbers); ``fields(key)`` its
    patched fields. A layout whose template cannot be made (a field's place not unique) is typed
    from then on, as one past the limit.
    """

    def __init__(self, template: Callable[[Hashable], object], fields: Callable[[Hashable], Sequence[str]],
                 limit: int = 16, vehicle: str = ""):
        self.vehicle = vehicle  # a fleet's vehicle (/infante_1): its frames in every message (with_vehicle_frames)
        self._template = lambda key: with_vehicle_frames(template(key), vehicle)
        self._fields, self._limit = fields, limit
        self._encoders: dict[Hashable, Callable[..., bytes] | None] = {}

    def encode(self, key: Hashable, *values) -> bytes | None:
        """The CDR of layout ``key`` with ``values`` (in its fields' order); None when it is typed (see the class)."""
        encoder = self._encoders.get(key, False)
        if encoder is False:
            if len(self._encoders) >= self._limit:
                return None
            try:
                encoder = CdrTemplate(self._template(key), self._fields(key)).encode
            except ValueError:
                encoder = None
            self._encoders[key] = encoder
        return encoder(*values) if encoder is not None else None

    def typed(self, msg):
        """A typed message of this encoder's kind with its vehicle's frames (the fallback past the layouts)."""
        return with_vehicle_frames(msg, self.vehicle)


def command_encoder(vehicle: str = "") -> PreSerialized:
    """Commands (``infante_msgs/ActuatorCommand``), a layout per ``source``."""
    return PreSerialized(lambda source: command_to_ros(ActuatorSample(0.0, 0.0, 0.0, 0.0, 0.0, source)),
                         lambda _: _STAMP + ("bow_plane_rad", "stern_plane_rad", "rudder_rad", "thrust_n"),
                         vehicle=vehicle)


def command_message(encoder: PreSerialized, t: float, bow: float, stern: float, rudder: float, thrust: float,
                    source: str):
    """The command for sim time ``t`` [s] (fins [rad], thrust [N]): CDR, or the typed message past the layouts."""
    sec, nanosec = stamp_parts(t)
    data = encoder.encode(source, sec, nanosec, float(bow), float(stern), float(rudder), float(thrust))
    return data if data is not None else encoder.typed(command_to_ros(ActuatorSample(t, bow, stern, rudder, thrust,
                                                                                       source)))


_STATUS_NUMBERS = ("solve_time_us", "iterations", "scheduled_speed_mps", "active_constraints", "max_slack",
                   "rejected_inputs", "late_steps", "input_age_s")


def status_encoder(vehicle: str = "") -> PreSerialized:
    """Controller statuses, a layout per (controller, mode, solver_status, fault_reason, saturated fins)."""
    def template(key):
        controller, mode, solver_status, fault_reason, saturated = key
        return status_to_ros(0.0, controller, mode, solver_status, fault_reason, saturated, **dict.fromkeys(
            _STATUS_NUMBERS, 0))
    return PreSerialized(template, lambda _: _STAMP + _STATUS_NUMBERS, vehicle=vehicle)


def status_message(encoder: PreSerialized, t: float, controller: str, mode: str, solver_status: str,
                   fault_reason: str, saturated: tuple[bool, bool, bool], **numbers):
    """The status of the step at ``t`` [s] (the fields as :func:`infante_ros.conversions.status_to_ros`)."""
    sec, nanosec = stamp_parts(t)
    data = encoder.encode((controller, mode, solver_status, fault_reason, tuple(saturated)), sec, nanosec,
                          float(numbers["solve_time_us"]), int(numbers["iterations"]),
                          float(numbers["scheduled_speed_mps"]), int(numbers["active_constraints"]),
                          float(numbers["max_slack"]), int(numbers["rejected_inputs"]), int(numbers["late_steps"]),
                          float(numbers["input_age_s"]))
    return data if data is not None else encoder.typed(status_to_ros(t, controller, mode, solver_status,
                                                                     fault_reason, saturated, **numbers))


_SETPOINT_NUMBERS = ("depth_m", "pitch_rad", "heading_rad", "yaw_rate_ff_rad_s", "surge_speed_mps",
                     "cross_track_error_m", "along_track_m", "los_target_north_m", "los_target_east_m",
                     "rudder_rad", "thrust_n", "target_s_m", "target_speed_mps", "along_track_error_m",
                     "target_cross_track_m", "path_leg")
#: The path follower's fields: NaN when the setpoint does not carry them (a line-of-sight law).
_FOLLOWER_NUMBERS = ("rudder_rad", "thrust_n", "target_s_m", "target_speed_mps", "along_track_error_m",
                     "target_cross_track_m")


def setpoint_encoder(vehicle: str = "") -> PreSerialized:
    """Guidance setpoints, a layout per (depth profile, whether the path follower commands rudder and thrust)."""
    return PreSerialized(lambda key: setpoint_to_ros(0, 0, depth_profile=key[0], commands_rudder_and_thrust=key[1],
                                                     **dict.fromkeys(_SETPOINT_NUMBERS, 0)),
                         lambda _: _STAMP + _SETPOINT_NUMBERS, vehicle=vehicle)


def setpoint_message(encoder: PreSerialized, sec: int, nanosec: int, depth_profile: str,
                     commands_rudder_and_thrust: bool = False, **numbers):
    """The setpoint stamped (sec, nanosec) (the fields as :func:`infante_ros.conversions.setpoint_to_ros`)."""
    for name in _FOLLOWER_NUMBERS:
        numbers.setdefault(name, math.nan)
    values = [float(numbers[name]) for name in _SETPOINT_NUMBERS[:-1]] + [int(numbers["path_leg"])]
    data = encoder.encode((depth_profile, bool(commands_rudder_and_thrust)), sec, nanosec, *values)
    return data if data is not None else encoder.typed(setpoint_to_ros(
        sec, nanosec, depth_profile=depth_profile, commands_rudder_and_thrust=commands_rudder_and_thrust, **numbers))


def path_encoder(vehicle: str = "") -> PreSerialized:
    """Paths (nav_msgs/Path in ``odom``), a layout per number of poses."""
    def fields(n: int) -> tuple[str, ...]:
        out = list(_STAMP)
        for i in range(n):
            out += [f"poses.{i}.header.stamp.sec", f"poses.{i}.header.stamp.nanosec",
                    f"poses.{i}.pose.position.x", f"poses.{i}.pose.position.y", f"poses.{i}.pose.position.z"]
        return tuple(out)
    return PreSerialized(lambda n: path_to_ros(0.0, [(0.0, 0.0, 0.0)] * n, [0.0] * n), fields, limit=8,
                         vehicle=vehicle)


def path_message(encoder: PreSerialized, t: float, points_ned: Sequence[tuple[float, float, float]],
                 point_times: Sequence[float]):
    """:func:`infante_ros.conversions.path_to_ros` (each pose stamped with its time), pre-serialized."""
    if len(point_times) != len(points_ned):
        return encoder.typed(path_to_ros(t, list(points_ned), list(point_times)))  # which says what is wrong
    values: list = [*stamp_parts(t)]
    for point, when in zip(points_ned, point_times):
        values += [*stamp_parts(when), *ned_to_enu(point)]
    data = encoder.encode(len(points_ned), *values)
    return data if data is not None else encoder.typed(path_to_ros(t, list(points_ned), list(point_times)))


def target_encoder(vehicle: str = "") -> PreSerialized:
    """The LOS target's marker: one layout."""
    return PreSerialized(lambda _: target_marker_to_ros(time_to_ros(0.0), 0.0, 0.0, 0.0),
                         lambda _: _STAMP + ("pose.position.x", "pose.position.y", "pose.position.z"), limit=1,
                         vehicle=vehicle)


def target_message(encoder: PreSerialized, sec: int, nanosec: int, north: float, east: float, down: float):
    """:func:`infante_ros.conversions.target_marker_to_ros` stamped (sec, nanosec), pre-serialized."""
    data = encoder.encode(None, sec, nanosec, *ned_to_enu((north, east, down)))
    if data is not None:
        return data
    stamp = time_to_ros(0.0)
    stamp.sec, stamp.nanosec = sec, nanosec
    return encoder.typed(target_marker_to_ros(stamp, north, east, down))
