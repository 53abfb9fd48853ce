"""What every guidance module shares: the configuration error and its range check (no rclpy)."""

from __future__ import annotations

import math

from infante_core.errors import InfanteError


class GuidanceConfigError(InfanteError, ValueError):
    """A guidance setting out of range; the message names the setting, its value and the bound."""


def check(name: str, value: float, low: float, high: float, unit: str) -> None:
    """Raise GuidanceConfigError naming ``name``, its value and the range unless low <= value <= high (finite)."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or not low <= value <= high:
        raise GuidanceConfigError(f"{name} = {value!r} {unit} is outside [{low}, {high}] {unit}")
