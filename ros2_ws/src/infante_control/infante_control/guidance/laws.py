"""Path-following laws (LOS, ILOS, ALOS) and the crab filter (no rclpy; see :mod:`.core` for the laws' equations)."""

from __future__ import annotations

import math

from infante_core.frames import wrap_angle

from infante_control.guidance.settings import GuidanceConfigError
from infante_control.guidance.settings import check as _check

#: The line-of-sight laws (:class:`LineOfSight`): a heading for the autopilot's heading loop.
LOS_LAWS = ("los", "ilos", "alos")
#: Every path-following law: the LOS laws and the seed's Lyapunov/backstepping follower
#: (:mod:`infante_control.guidance.follower`), which commands the rudder and the thrust itself.
GUIDANCE_LAWS = (*LOS_LAWS, "lyapunov")
#: Largest measured crab angle (heading to course) guidance compensates [rad]: beyond it the
#: reading is not a crab (the vehicle is barely moving or sliding sideways).
MAX_CRAB_RAD = 0.5
#: Below this forward speed over ground [m/s] atan2(v, u) is no crab angle: the filter holds.
MIN_CRAB_SPEED_MPS = 0.5
#: Largest rate of the filtered crab angle [rad/s] (a current turning with the vehicle on a 30 m
#: circle at 2.5 m/s changes the crab at most about 0.08 rad/s times the crab).
MAX_CRAB_RATE_RAD_S = 0.05


class CrabFilter:
    """The crab angle that guidance compensates: a tracking filter on the measured atan2(v, u).

    The raw crab carries the sway velocity's noise divided by the speed (0.01 m/s at 2 m/s is
    0.005 rad at every sample): fed straight into the heading setpoint, the heading loop flies
    it, and the gain-scheduled loop's derivative action turns it into rudder noise (0.08 m of
    cross-track RMS on the 100 m circle with the campaigns' noise; 0.575 m over the ``wide``
    campaign). The filter is the second-order tracker (level c and rate c')

        c' = c_rate + 2 w (z - c),   c_rate' = w^2 (z - c)

    of bandwidth w [rad/s], whose transfer function (2 w s + w^2) / (s + w)^2 is 1 at DC with
    zero steady error to a ramp: a crab that changes at a constant rate (a current as the
    vehicle turns) is followed without the lag a first-order low-pass would leave (tau times
    the rate); a sinusoidal crab of frequency W is followed to (W / w)^2. The noise's variance
    is cut by about 5 w Ts / 4 (Ts the guidance period). The state is bounded
    (``MAX_CRAB_RAD``, ``MAX_CRAB_RATE_RAD_S``), a reading that is not finite or is taken below
    ``MIN_CRAB_SPEED_MPS`` leaves it where it is, and ``bandwidth_rad_s`` = 0 passes the
    bounded reading through unfiltered (the law as it was).
    """

    def __init__(self, bandwidth_rad_s: float = 0.2):
        _check("crab_filter_bandwidth_rad_s", bandwidth_rad_s, 0.0, 10.0, "rad/s")
        self.bandwidth_rad_s = float(bandwidth_rad_s)
        self.reset()

    def reset(self) -> None:
        """Forget the state: the next reading starts the filter."""
        self.crab_rad: float | None = None
        self.rate_rad_s = 0.0

    def update(self, crab_rad: float, forward_speed_mps: float, dt_s: float) -> float | None:
        """The filtered crab [rad] after the reading ``crab_rad`` [rad] taken at ``forward_speed_mps`` [m/s].

        ``dt_s`` [s] is the time since the last reading. None until a usable reading has come.
        """
        usable = math.isfinite(crab_rad) and math.isfinite(forward_speed_mps) and forward_speed_mps >= \
            MIN_CRAB_SPEED_MPS
        if not usable:
            return self.crab_rad
        z = min(max(crab_rad, -MAX_CRAB_RAD), MAX_CRAB_RAD)
        if self.crab_rad is None or self.bandwidth_rad_s == 0.0:
            self.crab_rad = z
            return z
        w, dt = self.bandwidth_rad_s, min(max(dt_s, 0.0), 1.0)
        k = min(w * dt, 0.5)  # the Euler step stays stable and damped for w dt <= 0.5
        error = z - self.crab_rad
        crab = self.crab_rad + self.rate_rad_s * dt + 2.0 * k * error
        rate = self.rate_rad_s + k * k / dt * error if dt > 0 else self.rate_rad_s
        self.crab_rad = min(max(crab, -MAX_CRAB_RAD), MAX_CRAB_RAD)
        self.rate_rad_s = min(max(rate, -MAX_CRAB_RATE_RAD_S), MAX_CRAB_RATE_RAD_S)
        return self.crab_rad


class LineOfSight:
    """The heading law of path following and its state (see the module docstring).

    Parameters
    ----------
    law : str
        ``"los"``, ``"ilos"`` or ``"alos"``.
    lookahead_m : float
        Delta [m].
    alos_gain : float
        gamma [1/m]: the adaptation rate of beta_hat per metre of cross-track error and per m/s.
    ilos_sigma : float
        sigma [-]: the integral's weight in ILOS.
    max_correction_rad : float
        Bound on the correction (beta_hat, or atan(sigma y_int / Delta)) [rad].
    adapt_band_m : float
        The state adapts only while ``|e|`` is at most this [m].
    """

    def __init__(self, law: str = "alos", lookahead_m: float = 20.0, alos_gain: float = 0.05,
                 ilos_sigma: float = 0.2, max_correction_rad: float = 0.3, adapt_band_m: float = 5.0):
        if law not in LOS_LAWS:
            raise GuidanceConfigError(f"guidance_law = {law!r} is not one of {GUIDANCE_LAWS}"
                                      + (" (a line-of-sight law here)" if law in GUIDANCE_LAWS else ""))
        _check("lookahead_m", lookahead_m, 1.0, 1e4, "m")
        _check("alos_gain", alos_gain, 0.0, 10.0, "1/m")
        _check("ilos_sigma", ilos_sigma, 0.0, 10.0, "-")
        _check("los_max_correction_rad", max_correction_rad, 0.0, 1.0, "rad")
        _check("los_adapt_band_m", adapt_band_m, 0.0, 1e4, "m")
        self.adapt_band_m = adapt_band_m
        self.law, self.lookahead_m = law, lookahead_m
        self.alos_gain, self.ilos_sigma, self.max_correction_rad = alos_gain, ilos_sigma, max_correction_rad
        self.crab_rad = 0.0  # ALOS: beta_hat [rad]
        self.integral_m = 0.0  # ILOS: y_int [m]
        self.correction_rad = 0.0  # what the law adds to plain LOS, for the status [rad]

    def reset(self) -> None:
        """Forget the adapted state (beta_hat, y_int): on a new segment of a waypoint path."""
        self.crab_rad = self.integral_m = self.correction_rad = 0.0

    def heading(self, chi_p: float, e: float, speed_mps: float, dt_s: float) -> float:
        """The heading setpoint [rad] for path heading ``chi_p`` [rad] and cross-track error ``e`` [m]."""
        delta = self.lookahead_m
        if abs(e) > self.adapt_band_m:
            dt_s = 0.0  # conditional integration: far from the path the state holds
        if self.law == "alos":
            rate = self.alos_gain * speed_mps * e / math.hypot(delta, e)
            lim = self.max_correction_rad
            self.crab_rad = min(max(self.crab_rad + rate * dt_s, -lim), lim)
            self.correction_rad = self.crab_rad
            return wrap_angle(chi_p - self.crab_rad - math.atan2(e, delta))
        if self.law == "ilos":
            sigma = self.ilos_sigma
            self.integral_m += dt_s * delta * e / ((e + sigma * self.integral_m) ** 2 + delta * delta)
            if sigma > 0:
                bound = delta * math.tan(self.max_correction_rad) / sigma
                self.integral_m = min(max(self.integral_m, -bound), bound)
            plain = math.atan2(e, delta)
            chi = math.atan2(e + sigma * self.integral_m, delta)
            self.correction_rad = chi - plain
            return wrap_angle(chi_p - chi)
        return wrap_angle(chi_p - math.atan2(e, delta))
