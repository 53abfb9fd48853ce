"""Depth and speed profiles against time (no rclpy): depth positive down [m], speed [m/s], time [s]."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

from infante_core.ranges import COMMANDED_SPEED_MPS

from infante_control.guidance.settings import GuidanceConfigError
from infante_control.guidance.settings import check as _check

#: Forward-speed envelope [m/s]: the controllers are designed from 1.0 to 2.5 m/s.
SPEED_ENVELOPE_MPS = tuple(COMMANDED_SPEED_MPS)
DEPTH_PROFILES = ("constant", "step", "pulse", "ramp", "steps")


@dataclasses.dataclass(frozen=True)
class DepthProfile:
    """Commanded depth against time [m, positive down; s].

    kinds: ``constant`` (``depth_m``); ``step`` (``depth_m`` then ``final_m`` from ``start_s``);
    ``pulse`` (the seed's: ``depth_m + amplitude_m`` during the first half of every
    ``period_s`` from ``start_s``); ``ramp`` (``depth_m`` to ``final_m`` from ``start_s`` at
    ``rate_mps``); ``steps`` (``steps``: (time, depth) pairs, held from each time on).
    """

    kind: str = "constant"
    depth_m: float = 10.0
    final_m: float = 10.0
    start_s: float = 10.0
    amplitude_m: float = 8.0
    period_s: float = 100.0
    rate_mps: float = 0.5
    steps: tuple[tuple[float, float], ...] = ()
    depth_rating_m: float = 500.0

    def __post_init__(self) -> None:
        if self.kind not in DEPTH_PROFILES:
            raise GuidanceConfigError(f"depth_profile = {self.kind!r} is not one of {DEPTH_PROFILES}")
        _check("depth_m", self.depth_m, 0.0, self.depth_rating_m, "m")
        _check("start_s", self.start_s, 0.0, 1e7, "s")
        if self.kind in ("step", "ramp"):
            _check("depth_final_m", self.final_m, 0.0, self.depth_rating_m, "m")
        if self.kind == "pulse":
            _check("depth_m + pulse_amplitude_m", self.depth_m + self.amplitude_m, 0.0, self.depth_rating_m, "m")
            _check("pulse_period_s", self.period_s, 1.0, 1e7, "s")
        if self.kind == "ramp":
            _check("depth_rate_mps", self.rate_mps, 1e-3, 5.0, "m/s")
        if self.kind == "steps":
            if not self.steps:
                raise GuidanceConfigError("depth_steps must hold at least one (time, depth) pair, got none")
            previous = -math.inf
            for i, (t, d) in enumerate(self.steps):
                _check(f"depth_steps[{i}] time", t, 0.0, 1e7, "s")
                _check(f"depth_steps[{i}] depth", d, 0.0, self.depth_rating_m, "m")
                if t <= previous:
                    raise GuidanceConfigError(
                        f"depth_steps times must increase; step {i} at {t} s follows {previous} s")
                previous = t

    def __call__(self, t: float) -> float:
        """The commanded value at sim time ``t`` [s] (depth [m] or speed [m/s])."""
        if self.kind == "constant" or t < self.start_s and self.kind != "steps":
            return self.depth_m
        if self.kind == "step":
            return self.final_m
        if self.kind == "pulse":
            return self.depth_m + (self.amplitude_m if (t - self.start_s) % self.period_s < self.period_s / 2 else 0.0)
        if self.kind == "ramp":
            travelled = self.rate_mps * (t - self.start_s)
            delta = self.final_m - self.depth_m
            return self.final_m if travelled >= abs(delta) else self.depth_m + math.copysign(travelled, delta)
        depth = self.depth_m
        for step_time, step_depth in self.steps:
            if t >= step_time:
                depth = step_depth
        return depth


@dataclasses.dataclass(frozen=True)
class SpeedProfile:
    """Commanded forward speed [m/s], constant or ramped.

    ``initial_mps``, ramped linearly to ``final_mps`` between ``ramp_start_s`` and
    ``ramp_end_s`` (equal values: constant).
    """

    initial_mps: float = 2.0
    final_mps: float = 2.0
    ramp_start_s: float = 0.0
    ramp_end_s: float = 0.0

    def __post_init__(self) -> None:
        low, high = SPEED_ENVELOPE_MPS
        _check("speed_mps", self.initial_mps, low, high, "m/s")
        _check("speed_final_mps", self.final_mps, low, high, "m/s")
        if self.ramp_end_s < self.ramp_start_s:
            raise GuidanceConfigError(
                f"speed_ramp_end_s = {self.ramp_end_s} s must not precede speed_ramp_start_s = {self.ramp_start_s} s")

    def __call__(self, t: float) -> float:
        """The commanded value at sim time ``t`` [s] (depth [m] or speed [m/s])."""
        if t <= self.ramp_start_s or self.ramp_end_s <= self.ramp_start_s:
            return self.initial_mps if t <= self.ramp_start_s else self.final_mps
        if t >= self.ramp_end_s:
            return self.final_mps
        fraction = (t - self.ramp_start_s) / (self.ramp_end_s - self.ramp_start_s)
        return self.initial_mps + fraction * (self.final_mps - self.initial_mps)


def steps_from_flat(values: Sequence[float]) -> tuple[tuple[float, float], ...]:
    """[t0, d0, t1, d1, ...] -> ((t0, d0), (t1, d1), ...); an odd length is an error."""
    if len(values) % 2:
        raise GuidanceConfigError(f"depth_steps must be pairs of (time, depth), got {len(values)} numbers")
    return tuple((float(values[i]), float(values[i + 1])) for i in range(0, len(values), 2))
