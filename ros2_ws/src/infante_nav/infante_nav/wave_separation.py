"""Wave filtering for the controllers: the estimate's low-frequency part apart from the first-order waves.

The estimate's depth (and, if asked, pitch) split into their low-frequency part and the first-order
wave motion, so that the fins answer the first and let the second be (no rclpy).

**Why an observer, not a notch.** A sea is a band, not a line: at 2 m/s in sea state 4 the encounter
spectrum spreads over roughly 0.5-1.3 rad/s, and the depth loops cross over at a few tenths of a
rad/s. A notch wide enough for the band, or a low-pass below it, puts its phase lag inside the loops'
bandwidth; Fossen's observer with a wave model (Handbook of Marine Craft Hydrodynamics and Motion
Control, 2nd ed., sec. 11.3, the "wave filter") explains the measured motion as a low-frequency part
plus a narrow-band oscillation at the encounter frequency, and hands the controller the first with
little lag below the band. It is also the model the navigation filter already carries for the
pressure's wave head (:mod:`infante_nav.ekf`), at the same encounter frequency.

**The model, per channel** (depth z [m] with its rate, pitch theta [rad] with its rate)::

    d/dt xi     = eta_w
    d/dt eta_w  = -w_e^2 xi - 2 lambda w_e eta_w + sigma_w n_w     (wave motion: eta_w)
    d/dt eta    = nu                                             (low frequency: eta, its rate nu)
    d/dt nu     = sigma_a n_a
    y_value     = eta + eta_w              y_rate = nu - w_e^2 xi - 2 lambda w_e eta_w

``w_e`` the encounter frequency (:func:`encounter_frequency`, told the sea's peak and direction as
an operator is), ``lambda`` the spectrum's relative damping (Fossen: 0.05-0.2; 0.1 here),
``sigma_w = s sqrt(4 lambda w_e)`` so that the wave motion's stationary standard deviation is ``s``
(the sea's, at the vehicle's depth: :func:`wave_motion_sigmas`), ``sigma_a`` the low-frequency
motion's acceleration. A linear Kalman filter, its transition (matrix exponential, Van Loan's
noise) made again when the encounter frequency moves by more than 1 %.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from infante_core.frames import body_to_ned
from infante_core.samples import OdometrySample
from scipy.linalg import expm

#: the floor of the encounter frequency [rad/s]: a following sea met at the waves' own speed
MIN_ENCOUNTER_FREQUENCY = 0.05
RELATIVE_DAMPING = 0.1
CHANNELS = ("depth", "depth_pitch")


def encounter_frequency(w0: float, wave_direction_rad: float, velocity_north: float, velocity_east: float,
                        gravity: float = 9.81) -> float:
    """The waves' frequency ``w0`` [rad/s] as a vehicle with that velocity over ground (NED [m/s]) meets them.

    ``w0 - k0 U cos(beta - course)``, ``k0 = w0^2 / g`` (deep water), the waves going towards
    ``wave_direction_rad``; floored at :data:`MIN_ENCOUNTER_FREQUENCY`.
    """
    along = velocity_north * math.cos(wave_direction_rad) + velocity_east * math.sin(wave_direction_rad)
    return max(abs(w0 - w0 * w0 / gravity * along), MIN_ENCOUNTER_FREQUENCY)


def wave_motion_sigmas(field, depth_m: float) -> tuple[float, float]:
    """The water's first-order motion at ``depth_m`` [m] in ``field`` (a WaveField): heave [m] and slope [rad] sigmas.

    The particles' vertical excursion ``a e^(-kz)`` and the slope of their orbits ``k a e^(-kz)``, each
    component's, as standard deviations: what a sea-state forecast tells the operator.
    """
    decay = np.exp(-field.k * max(depth_m, 0.0))
    heave = float(math.sqrt(np.sum((field.a * decay) ** 2) / 2.0))
    slope = float(math.sqrt(np.sum((field.k * field.a * decay) ** 2) / 2.0))
    return heave, slope


@dataclasses.dataclass(frozen=True)
class SeparationSettings:
    """The separator's figures: the sea as told, and each channel's noise.

    ``peak_frequency_rad_s`` and ``wave_direction_rad`` the sea's (towards, NED); ``heave_sigma_m`` and
    ``pitch_sigma_rad`` the wave motion's standard deviations (:func:`wave_motion_sigmas`);
    ``*_accel_sigma`` the low-frequency motion's acceleration [m/s^2, rad/s^2]; ``*_noise`` the
    estimate's own noise on the value and on the rate.
    """

    peak_frequency_rad_s: float
    wave_direction_rad: float
    heave_sigma_m: float
    pitch_sigma_rad: float
    relative_damping: float = RELATIVE_DAMPING
    depth_accel_sigma: float = 0.02
    pitch_accel_sigma: float = 0.02
    depth_noise_m: float = 0.05
    depth_rate_noise_mps: float = 0.05
    pitch_noise_rad: float = 0.005
    pitch_rate_noise_rad_s: float = 0.005
    gravity: float = 9.81
    #: which channels are separated: "depth" (depth and its rate; pitch passes as measured) or "depth_pitch"
    channels: str = "depth"

    def __post_init__(self) -> None:
        for name in ("peak_frequency_rad_s", "heave_sigma_m", "pitch_sigma_rad", "relative_damping",
                     "depth_accel_sigma", "pitch_accel_sigma", "depth_noise_m", "depth_rate_noise_mps",
                     "pitch_noise_rad", "pitch_rate_noise_rad_s", "gravity"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
                    or value <= 0:
                raise ValueError(f"wave separation {name} must be a finite number > 0, got {value!r}")
        if self.channels not in CHANNELS:
            raise ValueError(f"wave separation channels must be one of {CHANNELS}, got {self.channels!r}")
        if not math.isfinite(self.wave_direction_rad):
            raise ValueError(f"wave separation wave_direction_rad must be finite, got {self.wave_direction_rad!r}")


class _Channel:
    """One channel's Kalman filter: states (xi, eta_w, eta, nu), measurements (value, rate)."""

    def __init__(self, wave_sigma: float, accel_sigma: float, value_noise: float, rate_noise: float,
                 damping: float, value: float, rate: float):
        self.wave_sigma, self.accel_sigma, self.damping = wave_sigma, accel_sigma, damping
        self.R = np.diag([value_noise ** 2, rate_noise ** 2])
        self.x = np.array([0.0, 0.0, value, rate])
        self.P = np.diag([(wave_sigma / 0.5) ** 2, wave_sigma ** 2, value_noise ** 2, rate_noise ** 2])
        self._made_for: tuple[float, float] | None = None

    def _matrices(self, w: float, dt: float) -> None:
        if self._made_for is not None and self._made_for[1] == dt and abs(self._made_for[0] - w) <= 0.01 * w:
            return
        lam = self.damping
        A = np.array([[0.0, 1.0, 0.0, 0.0], [-w * w, -2 * lam * w, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0],
                      [0.0, 0.0, 0.0, 0.0]])
        qw = self.wave_sigma * math.sqrt(4.0 * lam * w)
        Qc = np.diag([0.0, qw * qw, 0.0, self.accel_sigma ** 2])
        n = 4
        big = np.zeros((2 * n, 2 * n))  # Van Loan: the transition and the noise it gathers over dt
        big[:n, :n], big[:n, n:], big[n:, n:] = -A, Qc, A.T
        e = expm(big * dt)
        self.F = e[n:, n:].T
        self.Q = self.F @ e[:n, n:]
        self.H = np.array([[0.0, 1.0, 1.0, 0.0], [-w * w, -2 * lam * w, 0.0, 1.0]])
        self._made_for = (w, dt)

    def update(self, w: float, dt: float, value: float, rate: float) -> tuple[float, float]:
        """One step of ``dt`` [s] at encounter frequency ``w``, then the correction; the low-frequency (value, rate)."""
        if dt > 0:
            self._matrices(w, dt)
            self.x = self.F @ self.x
            self.P = self.F @ self.P @ self.F.T + self.Q
        elif self._made_for is None:
            self._matrices(w, 0.1)
        innovation = np.array([value, rate]) - self.H @ self.x
        S = self.H @ self.P @ self.H.T + self.R
        K = np.linalg.solve(S, self.H @ self.P).T
        self.x = self.x + K @ innovation
        self.P = (np.eye(4) - K @ self.H) @ self.P
        self.P = 0.5 * (self.P + self.P.T)
        return float(self.x[2]), float(self.x[3])


class WaveSeparator:
    """The controllers' wave filter: an estimate in, its low-frequency depth, pitch and their rates out.

    :meth:`update` takes the navigation filter's :class:`OdometrySample` and gives the same sample
    with ``z``, ``theta``, ``w`` and ``q`` replaced by their low-frequency parts (``w`` from the
    low-frequency depth rate and pitch: ``(z_dot + u sin theta) / cos theta``); the rest unchanged.
    :attr:`wave_depth_m` is the depth's wave part the last update took out.
    """

    def __init__(self, settings: SeparationSettings):
        self.settings = settings
        self._depth: _Channel | None = None
        self._pitch: _Channel | None = None
        self._time: float | None = None
        self.wave_depth_m = 0.0
        self.encounter_rad_s = settings.peak_frequency_rad_s

    def update(self, estimate: OdometrySample) -> OdometrySample:
        """The low-frequency estimate at ``estimate.time`` (a stamp not after the last one holds the step at 0)."""
        s = self.settings
        e = estimate
        sphi, cphi, sth, cth = math.sin(e.phi), math.cos(e.phi), math.sin(e.theta), math.cos(e.theta)
        north, east, z_dot = body_to_ned((e.phi, e.theta, e.psi), (e.u, e.v, e.w))
        theta_dot = cphi * e.q - sphi * e.r
        w = encounter_frequency(s.peak_frequency_rad_s, s.wave_direction_rad, north, east, s.gravity)
        self.encounter_rad_s = w
        if self._depth is None or self._pitch is None or self._time is None:
            self._depth = _Channel(s.heave_sigma_m, s.depth_accel_sigma, s.depth_noise_m, s.depth_rate_noise_mps,
                                   s.relative_damping, e.z, z_dot)
            self._pitch = _Channel(s.pitch_sigma_rad, s.pitch_accel_sigma, s.pitch_noise_rad,
                                   s.pitch_rate_noise_rad_s, s.relative_damping, e.theta, theta_dot)
            dt = 0.0
        else:
            dt = max(e.time - self._time, 0.0)
        self._time = max(e.time, self._time) if self._time is not None else e.time
        z_lf, z_dot_lf = self._depth.update(w, dt, e.z, z_dot)
        theta_lf, theta_dot_lf = self._pitch.update(w, dt, e.theta, theta_dot)
        self.wave_depth_m = e.z - z_lf
        c = math.cos(theta_lf)
        w_lf = (z_dot_lf + e.u * math.sin(theta_lf)) / c if abs(c) > 1e-6 else e.w
        q_lf = (theta_dot_lf + sphi * e.r) / cphi if abs(cphi) > 1e-6 else e.q
        if s.channels == "depth":
            w_lf = (z_dot_lf + e.u * sth) / cth if abs(cth) > 1e-6 else e.w
            return dataclasses.replace(e, z=z_lf, w=w_lf)
        return dataclasses.replace(e, z=z_lf, theta=theta_lf, w=w_lf, q=q_lf)
