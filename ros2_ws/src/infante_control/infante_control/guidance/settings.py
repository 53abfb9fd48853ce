"""What every guidance module shares: the settings, the configuration error and its range check (no rclpy).

:class:`GuidanceSettings` is every guidance setting, typed, with its default: a scenario's
``guidance`` section and the guidance node's parameters are both read into it. Units are in the
names; positions NED [m], headings compass [rad], depth positive down [m]. The one setting with
no default is ``depth_rating_m``: the deepest depth guidance may ask, which the caller takes from
the vehicle it flies (the plant parameters' ``depth_rating``); nothing here reads a file.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping

from infante_core.errors import InfanteError


class GuidanceConfigError(InfanteError, ValueError):
    """A guidance setting out of range; the message names the setting, its value and the bound."""


def check(name: str, value: float, low: float, high: float, unit: str) -> None:
    """Raise GuidanceConfigError naming ``name``, its value and the range unless low <= value <= high (finite)."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or not low <= value <= high:
        raise GuidanceConfigError(f"{name} = {value!r} {unit} is outside [{low}, {high}] {unit}")


@dataclasses.dataclass(frozen=True)
class GuidanceSettings:
    """Every guidance setting (see the guidance node's parameter descriptors for each one's meaning).

    Types are checked at construction (a float accepts an int, never a bool; the lists are tuples of
    numbers); ranges are checked where the guidance core is built from them
    (:func:`infante_control.guidance.core.build_guidance`), by the part that uses each.
    """

    period_s: float = 0.1
    path: str = "circle"
    heading_rad: float = 0.0
    circle_center_north_m: float = 0.0
    circle_center_east_m: float = 100.0
    circle_radius_m: float = 100.0
    circle_clockwise: bool = True
    helix_depth_per_lap_m: float = 10.0
    waypoints: tuple[float, ...] = (0.0, 0.0, 200.0, 0.0)
    acceptance_radius_m: float = 10.0
    fillet_radius_m: float = 0.0
    lawnmower_start_north_m: float = 0.0
    lawnmower_start_east_m: float = 0.0
    lawnmower_heading_rad: float = 0.0
    lawnmower_leg_length_m: float = 200.0
    lawnmower_spacing_m: float = 50.0
    lawnmower_legs: int = 4
    lawnmower_turn_right: bool = True
    lookahead_m: float = 20.0
    turn_radius_m: float = 30.0
    guidance_law: str = "alos"
    alos_gain: float = 0.05
    ilos_sigma: float = 0.2
    los_max_correction_rad: float = 0.3
    los_adapt_band_m: float = 5.0
    crab_compensation: bool = True
    crab_filter_bandwidth_rad_s: float = 0.2
    # the Lyapunov/backstepping follower (guidance_law 'lyapunov'; infante_control.guidance.follower)
    follower_approach_angle_rad: float = 1.0
    follower_approach_gain_per_m: float = 0.05
    follower_target_gain_per_s: float = 1.5
    follower_heading_gain_per_s: float = 0.5
    follower_yaw_rate_gain_per_s: float = 1.0
    follower_coupling_gain: float = 0.002
    follower_surge_gain_per_s: float = 0.5
    follower_adaptation_rate: float = 1.0
    follower_adaptation_bound: float = 0.6
    follower_crab_filter_rad_s: float = 0.5
    follower_curvature_window_m: float = 10.0
    depth_profile: str = "constant"
    depth_m: float = 10.0
    depth_final_m: float = 10.0
    depth_start_s: float = 10.0
    pulse_amplitude_m: float = 8.0
    pulse_period_s: float = 100.0
    depth_rate_mps: float = 0.5
    depth_steps: tuple[float, ...] = (0.0, 10.0)
    speed_mps: float = 2.0
    speed_final_mps: float = 2.0
    speed_ramp_start_s: float = 0.0
    speed_ramp_end_s: float = 0.0
    #: the deepest depth guidance may ask [m]: the vehicle's rating or less; no default (plant data)
    depth_rating_m: float = dataclasses.field(kw_only=True)

    def __post_init__(self):
        for name, kind in _FIELD_TYPES.items():
            object.__setattr__(self, name, _typed(name, getattr(self, name), kind))

    @classmethod
    def from_mapping(cls, values: Mapping, depth_rating_m: float | None = None) -> GuidanceSettings:
        """Settings from a mapping (a scenario's section, a node's parameters); the rest keep their defaults.

        ``depth_rating_m``: the rating to use when ``values`` has none (the vehicle's) [m].
        Raises GuidanceConfigError naming an unknown setting, or one of the wrong type.
        """
        if not isinstance(values, Mapping):
            raise GuidanceConfigError(f"guidance settings must be a mapping, got {values!r}")
        unknown = sorted(set(values) - set(FIELDS))
        if unknown:
            raise GuidanceConfigError(f"unknown guidance setting(s) {unknown}")
        given = dict(values)
        if "depth_rating_m" not in given:
            if depth_rating_m is None:
                raise GuidanceConfigError("depth_rating_m is not given: the vehicle's depth rating [m] is needed")
            given["depth_rating_m"] = depth_rating_m
        return cls(**given)

    def as_dict(self) -> dict:
        """Every setting by name, the tuples as lists (what a ROS parameter or a YAML section holds)."""
        return {name: list(value) if isinstance(value, tuple) else value
                for name, value in ((f, getattr(self, f)) for f in FIELDS)}

    def replace(self, **changes) -> GuidanceSettings:
        """A copy with ``changes`` (checked as at construction)."""
        return dataclasses.replace(self, **changes)


#: The settings' names, in declaration order.
FIELDS = tuple(f.name for f in dataclasses.fields(GuidanceSettings))
_FIELD_TYPES = typing.get_type_hints(GuidanceSettings)


def _typed(name: str, value, kind):
    """``value`` as the setting's type, or GuidanceConfigError naming the setting and the value."""
    if kind is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif kind is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif kind in (bool, str):
        if isinstance(value, kind):
            return value
    else:  # tuple[float, ...]
        if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                    for v in value):
            return tuple(float(v) for v in value)
        raise GuidanceConfigError(f"{name} must be a list of numbers, got {value!r}")
    raise GuidanceConfigError(f"{name} must be a {kind.__name__}, got {value!r}")
