"""Surge speed loop on thrust: drag feed-forward plus PI with anti-windup (pure, no rclpy).

thrust = -X_uu u_ref ``|u_ref|`` + Kp (u_ref - u) + Ki * integral, clipped to the thrust limits;
the integrator stops while the output is saturated in the direction of the error.
"""

from __future__ import annotations

import math

from infante_core.errors import InputError


class SurgeController:
    """Parameters: X_uu [kg/m] (drag, negative), thrust limits [N], Kp [N s/m], Ki [N/m], Ts [s]."""

    def __init__(self, X_uu: float, thrust_min: float, thrust_max: float, sample_time_s: float,
                 kp: float = 1500.0, ki: float = 300.0):
        if not (math.isfinite(sample_time_s) and sample_time_s > 0):
            raise InputError(f"sample_time_s must be > 0, got {sample_time_s!r}")
        for name, value in (("X_uu", X_uu), ("thrust_min", thrust_min), ("thrust_max", thrust_max), ("kp", kp),
                            ("ki", ki)):
            if not math.isfinite(value):
                raise InputError(f"SurgeController: {name} must be finite, got {value!r}")
        if not thrust_min < thrust_max:
            raise InputError(f"SurgeController: thrust_min ({thrust_min!r} N) must be below thrust_max "
                             f"({thrust_max!r} N)")
        if kp < 0 or ki < 0:
            raise InputError(f"SurgeController: kp and ki must be >= 0, got kp={kp!r}, ki={ki!r}")
        self.X_uu, self.t_min, self.t_max = X_uu, thrust_min, thrust_max
        self.ts, self.kp, self.ki = sample_time_s, kp, ki
        self.integral = 0.0

    def step(self, speed_ref: float, speed: float) -> float:
        """Thrust [N] for a commanded and a measured forward speed [m/s]."""
        error = speed_ref - speed
        feedforward = -self.X_uu * speed_ref * abs(speed_ref)
        raw = feedforward + self.kp * error + self.ki * self.integral
        thrust = min(max(raw, self.t_min), self.t_max)
        if raw == thrust or (raw > thrust) != (error > 0):
            self.integral += error * self.ts
        return thrust
