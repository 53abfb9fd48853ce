"""Altitude mode: hold the vehicle a given height above the seabed, as a depth setpoint (pure, no rclpy).

The depth controllers (the MPC and the gain-scheduled one) track a depth; the altitude mode gives
them one: the seabed's depth under the vehicle, as the DVL measures it (the estimate's depth plus
the DVL's altitude), less the altitude asked for. The seabed's depth is filtered by an alpha-beta
filter (its depth and its rate along the track, ``seabed_time_constant_s``): the roughness and the
altitude's noise stay out of the setpoint, and its rate is the slope times the speed. **Slope
feed-forward**: the setpoint leads by that rate times ``lead_s`` (the depth loops' lag), so that
on a slope the vehicle climbs with the seabed instead of behind it. **Minimum altitude**: the
setpoint is never deeper than the seabed less ``min_altitude_m``, and when the measured altitude
falls below it the setpoint is pulled up by the shortfall at once. Without bottom lock the last
seabed estimate is held and its rate decays (the vehicle flies level at its last depth).
"""

from __future__ import annotations

import dataclasses
import math

from infante_core.errors import InfanteError


class AltitudeConfigError(InfanteError, ValueError):
    """An altitude mode that cannot be flown; the message names the field and the value."""


@dataclasses.dataclass(frozen=True)
class AltitudeSettings:
    """The altitude asked for and the filter's figures [m, s]."""

    altitude_m: float = 10.0
    min_altitude_m: float = 4.0
    seabed_time_constant_s: float = 3.0
    lead_s: float = 2.0
    slope_feedforward: bool = True
    hold_decay_s: float = 10.0

    def __post_init__(self) -> None:
        for name, low, high in (("altitude_m", 0.5, 200.0), ("min_altitude_m", 0.5, 200.0),
                                ("seabed_time_constant_s", 0.1, 120.0), ("lead_s", 0.0, 120.0),
                                ("hold_decay_s", 0.1, 600.0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or not low <= value <= high:
                raise AltitudeConfigError(f"altitude mode {name} must be a number in [{low:g}, {high:g}], "
                                          f"got {value!r}")
        if self.min_altitude_m > self.altitude_m:
            raise AltitudeConfigError(f"altitude mode min_altitude_m {self.min_altitude_m:g} m is above its "
                                      f"altitude_m {self.altitude_m:g} m")
        if not isinstance(self.slope_feedforward, bool):
            raise AltitudeConfigError(f"altitude mode slope_feedforward must be true or false, "
                                      f"got {self.slope_feedforward!r}")


class AltitudeHold:
    """The depth setpoint [m] that holds :attr:`settings.altitude_m` above the seabed (see the module docstring)."""

    def __init__(self, settings: AltitudeSettings, depth_rating_m: float = 500.0):
        self.settings = settings
        self.depth_rating_m = float(depth_rating_m)
        self.seabed_m: float | None = None  # the filtered seabed depth [m]
        self.seabed_rate_mps = 0.0  # its rate along the track [m/s, down]
        self._time: float | None = None
        self.last_altitude_m: float | None = None

    def update(self, t: float, depth_m: float, altitude_m: float | None) -> float:
        """The setpoint at ``t`` [s] for a vehicle at ``depth_m`` [m] whose DVL reads ``altitude_m`` (None: no lock).

        Before the first altitude reading, the vehicle's own depth.
        """
        s = self.settings
        dt = 0.0 if self._time is None else min(max(t - self._time, 0.0), 5.0)
        self._time = t if self._time is None else max(t, self._time)
        measured = altitude_m is not None and math.isfinite(altitude_m) and altitude_m >= 0.0
        if self.seabed_m is None:
            if not measured:
                return min(max(depth_m, 0.0), self.depth_rating_m)
            self.seabed_m, self.seabed_rate_mps = depth_m + altitude_m, 0.0
        else:
            predicted = self.seabed_m + self.seabed_rate_mps * dt
            if measured:
                # an alpha-beta filter of bandwidth 1 / tau (critically damped): depth and rate
                w = 1.0 / s.seabed_time_constant_s
                alpha = min(2.0 * w * dt, 1.0)
                beta = w * w * dt
                residual = depth_m + altitude_m - predicted
                self.seabed_m = predicted + alpha * residual
                self.seabed_rate_mps = self.seabed_rate_mps + beta * residual
            else:
                self.seabed_m = predicted
                self.seabed_rate_mps *= math.exp(-dt / s.hold_decay_s)
        self.last_altitude_m = altitude_m if measured else None
        lead = s.lead_s * self.seabed_rate_mps if s.slope_feedforward else 0.0
        setpoint = self.seabed_m + lead - s.altitude_m
        setpoint = min(setpoint, self.seabed_m - s.min_altitude_m)
        if measured and altitude_m < s.min_altitude_m:  # too close now: up by the shortfall, whatever the filter says
            setpoint = min(setpoint, depth_m - (s.min_altitude_m - altitude_m))
        return min(max(setpoint, 0.0), self.depth_rating_m)
