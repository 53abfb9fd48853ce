"""Depth reference model for the MPC autopilot: a limited depth profile and its dive pitch.

The profile is rate- and acceleration-limited; pure Python, no rclpy.

A depth setpoint step becomes a trapezoidal-velocity profile (accelerate at ``max_accel_mps2``,
cruise at ``max_rate_per_speed * U``, brake on the curve ``v = sqrt(2 a |e|)`` so the profile
lands on the setpoint without overshoot). The MPC tracks this profile, with its rate as preview,
instead of the raw step. A raw step makes the MPC ride its constraints for the whole manoeuvre
(fins saturated, pitch at its bound): the plan is then bang-bang, and the active set changes at
every sample, which is what costs an ADMM solver hundreds of iterations. A feasible profile
keeps the plan interior most of the time, the fins unsaturated and the solve time flat.

The dive pitch feed-forward ``theta_ff = -asin(z_dot_ref / U)`` (capped at
``max_dive_pitch_rad``) is the pitch of a straight glide at the profile's depth rate. Without it
the pitch weight holds the hull level and the fins are used as lift for the whole descent (the
bow plane then sits on its limit). Frame: z positive down (NED), theta positive nose up, so
diving (z_dot > 0) needs a nose-down (negative) pitch.
"""

from __future__ import annotations

import dataclasses
import math

from infante_core.errors import InputError


@dataclasses.dataclass(frozen=True)
class DepthReferenceSettings:
    """Limits of the depth profile.

    Attributes
    ----------
    max_rate_per_speed : float
        Largest depth rate as a fraction of the forward speed [(m/s) per (m/s)]; 0.225 at 2 m/s
        gives 0.45 m/s, a glide at 0.15 rad of pitch plus some fin lift.
    max_accel_mps2 : float
        Largest depth acceleration [m/s^2].
    max_dive_pitch_rad : float
        Cap on the dive pitch feed-forward [rad]; keep it inside the MPC's soft pitch bound.
    min_speed_mps : float
        Forward speed used below this one, so the rate limit never vanishes [m/s].
    accel_reference_speed_mps : float
        When > 0, ``max_accel_mps2`` holds at this speed and the acceleration limit scales with
        (U / this)^2, as the fins' authority does [m/s]; 0: the same limit at every speed.
    """

    max_rate_per_speed: float = 0.225
    max_accel_mps2: float = 0.1
    max_dive_pitch_rad: float = 0.15
    min_speed_mps: float = 0.5
    accel_reference_speed_mps: float = 0.0

    def __post_init__(self) -> None:
        for name in ("max_rate_per_speed", "max_accel_mps2", "min_speed_mps"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise InputError(f"{name} must be a finite number > 0, got {v!r}")
        if not (math.isfinite(self.accel_reference_speed_mps) and self.accel_reference_speed_mps >= 0):
            raise InputError(f"accel_reference_speed_mps must be a finite number >= 0, "
                             f"got {self.accel_reference_speed_mps!r}")
        if not (math.isfinite(self.max_dive_pitch_rad) and 0 <= self.max_dive_pitch_rad < math.pi / 2):
            raise InputError(f"max_dive_pitch_rad must be in [0, pi/2) rad, got {self.max_dive_pitch_rad!r}")


class DepthReferenceModel:
    """The depth profile's state (reference depth [m, down] and its rate [m/s]) and its update.

    Parameters
    ----------
    settings : DepthReferenceSettings
    sample_time_s : float
        Update period [s].
    """

    def __init__(self, settings: DepthReferenceSettings, sample_time_s: float):
        if not (math.isfinite(sample_time_s) and sample_time_s > 0):
            raise InputError(f"sample_time_s must be > 0 s, got {sample_time_s!r}")
        self.settings = settings
        self.sample_time_s = sample_time_s
        self.depth_m: float | None = None
        self.rate_mps = 0.0

    def reset(self) -> None:
        """Forget the profile; the next ``step`` starts it at the measured depth."""
        self.depth_m = None
        self.rate_mps = 0.0

    def step(self, target_depth_m: float, measured_depth_m: float, speed_mps: float) -> tuple[float, float]:
        """Advance one sample toward ``target_depth_m``; returns (reference depth [m], rate [m/s])."""
        s, dt = self.settings, self.sample_time_s
        if self.depth_m is None:
            self.depth_m, self.rate_mps = float(measured_depth_m), 0.0
        speed = max(speed_mps, s.min_speed_mps)
        v_max = s.max_rate_per_speed * speed
        a = s.max_accel_mps2
        if s.accel_reference_speed_mps > 0:
            a *= (speed / s.accel_reference_speed_mps) ** 2
        a_dt = a * dt
        error = target_depth_m - self.depth_m
        # braking curve of the discrete profile: from rate v, braking at a per sample covers
        # v^2 / (2 a) + v dt / 2, so the fastest rate that still stops at the target is the root
        braking = a * (math.sqrt(0.25 * dt * dt + 2.0 * abs(error) / a) - 0.5 * dt)
        wanted = math.copysign(min(v_max, braking), error)
        self.rate_mps += min(max(wanted - self.rate_mps, -a_dt), a_dt)
        step = self.rate_mps * dt
        reaches = abs(error) <= abs(step) + 1e-9 and step * error >= 0.0
        if reaches and abs(self.rate_mps) <= a_dt + 1e-12:  # it can stop within this sample: land
            self.depth_m, self.rate_mps = float(target_depth_m), 0.0
        else:
            self.depth_m += step
        return self.depth_m, self.rate_mps

    def shift(self, depth_m: float) -> None:
        """Move the profile to ``depth_m`` keeping its rate (the governor pulled it back) [m]."""
        self.depth_m = float(depth_m)

    def dive_pitch_rad(self, speed_mps: float) -> float:
        """Pitch of a straight glide at the current profile rate [rad, nose up positive]."""
        s = self.settings
        ratio = self.rate_mps / max(speed_mps, s.min_speed_mps)
        pitch = -math.asin(min(max(ratio, -1.0), 1.0))
        return min(max(pitch, -s.max_dive_pitch_rad), s.max_dive_pitch_rad)
