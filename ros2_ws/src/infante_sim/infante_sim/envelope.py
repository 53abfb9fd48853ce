"""The vehicle's operating envelope: when a run has lost the vehicle (pure, no rclpy).

A run whose vehicle leaves the water, pitches past a bound, goes deeper than its rating or
flies without any command for a while has failed, whatever else it reports. The simulator
checks the true state against this at every step and stops the run on the first breach.
"""

from __future__ import annotations

import dataclasses
import math

from infante_core.errors import InputError


@dataclasses.dataclass(frozen=True)
class Envelope:
    """Bounds of a run that still has its vehicle.

    Parameters
    ----------
    max_pitch_rad : float
        Largest pitch magnitude [rad] (> 0).
    above_surface_m : float
        How far above the surface (depth < -this) the vehicle may be [m] (>= 0): the model has
        no free surface, so a vehicle that broaches keeps climbing in it.
    depth_rating_m : float
        The deepest the hull is rated for [m] (> 0).
    silent_s : float
        Sim time without an applied command after which the controller is taken as silent
        [s]; 0 never.

    Examples
    --------
    >>> env = Envelope(max_pitch_rad=1.0, above_surface_m=1.0, depth_rating_m=500.0, silent_s=3.0)
    >>> env.breach(time=10.0, depth=12.0, pitch=0.1, last_command_time=9.9)
    ''
    >>> env.breach(time=10.0, depth=-14.0, pitch=0.1, last_command_time=9.9)
    'above the surface: depth -14.00 m (bound -1 m) at t = 10.00 s'
    >>> env.breach(time=10.0, depth=12.0, pitch=1.08, last_command_time=9.9)
    'pitch 1.080 rad beyond +/- 1 rad at t = 10.00 s'
    >>> env.breach(time=40.0, depth=12.0, pitch=0.0, last_command_time=10.0)
    'controller silent: no command applied for 30.00 s of sim time (bound 3 s) at t = 40.00 s'
    """

    max_pitch_rad: float = 1.0
    above_surface_m: float = 1.0
    depth_rating_m: float = 500.0
    silent_s: float = 3.0

    def __post_init__(self) -> None:
        checks = (("max_pitch_rad", self.max_pitch_rad > 0), ("above_surface_m", self.above_surface_m >= 0),
                  ("depth_rating_m", self.depth_rating_m > 0), ("silent_s", self.silent_s >= 0))
        for name, ok in checks:
            value = getattr(self, name)
            if not (math.isfinite(value) and ok):
                raise InputError(f"envelope '{name}' is out of range: {value!r}")

    def breach(self, time: float, depth: float, pitch: float, last_command_time: float) -> str:
        """Why the vehicle is out of its envelope at ``time`` [s] ("" while it is inside).

        ``depth`` [m, down], ``pitch`` [rad] (the true state), ``last_command_time``: sim time of
        the last applied command [s].
        """
        if not (math.isfinite(depth) and math.isfinite(pitch)):
            return f"state not finite at t = {time:.2f} s (depth {depth!r}, pitch {pitch!r})"
        if depth < -self.above_surface_m:
            return f"above the surface: depth {depth:.2f} m (bound {-self.above_surface_m:g} m) at t = {time:.2f} s"
        if depth > self.depth_rating_m:
            return f"below the depth rating: depth {depth:.2f} m (rating {self.depth_rating_m:g} m) at t = {time:.2f} s"
        if abs(pitch) > self.max_pitch_rad:
            return f"pitch {pitch:.3f} rad beyond +/- {self.max_pitch_rad:g} rad at t = {time:.2f} s"
        silent = time - last_command_time
        if self.silent_s > 0 and silent > self.silent_s + 1e-9:
            return (f"controller silent: no command applied for {silent:.2f} s of sim time "
                    f"(bound {self.silent_s:g} s) at t = {time:.2f} s")
        return ""
