"""INFANTE's navigation filter: an extended Kalman filter on IMU, DVL, pressure, AHRS and GNSS (numpy, no rclpy).

State (22), NED world, FRD body, at the centre of gravity:

=====  =========================================  ======
 i     quantity                                    unit
=====  =========================================  ======
0-2    position N, E, D (D = depth)                m
3-5    velocity over ground u, v, w (body FRD)     m/s
6      heading psi (ZYX yaw)                       rad
7-9    accelerometer biases (body)                 m/s^2
10     z-gyro bias                                 rad/s
11     the AHRS heading's bias                     rad
12     the DVL's scale factor k                    -
13-15  the DVL's misalignment (roll, pitch, yaw)   rad
16     the pressure depth's offset b_z              m
17     the pressure depth's density scale e         -
18-19  the water current, north and east            m/s
20-21  the waves' pressure head and its rate        m, m/s
=====  =========================================  ======

The DVL's calibration states (12-15) are random constants with the prior the filter is told
(``FilterNoise.dvl_scale_factor_sigma``, ``dvl_misalignment_sigma``); with a prior of zero (the
default) their rows of P are zero and stay zero, and the filter is the 12-state one it was. So are
the pressure's (16-17): the sensor's offset and the day's atmosphere against the assumed one
(``FilterNoise.pressure_offset_sigma_m``) and the water's density against the assumed one
(``density_scale_sigma``); a depth estimate carries their uncertainty even where nothing observes them.
The current (18-19) is a first-order Gauss-Markov process the filter carries when its DVL gives a
water track (``current_sigma_mps``): bottom and water track together observe it, and when bottom lock
is lost the water track and the current estimate carry the velocity on. The waves' pressure head
(20-21) is Fossen's second-order wave model at the encounter frequency (the sea's peak frequency the
filter is told, shifted by the vehicle's speed along the waves' direction): the pressure sensor reads
the depth plus that head, and the DVL and the IMU, which do not, let the filter tell them apart, so the
depth estimate does not follow the waves (``wave_frequency_rad_s``; 0: no wave states).

The IMU drives the prediction (a strapdown mechanisation in the body frame):

    p_dot   = R(phi, theta, psi) v
    v_dot   = (f - b_a) + g_b(phi, theta) - omega x v,   omega = omega_m - (0, 0, b_gz)
    psi_dot = (q sin(phi) + r cos(phi)) / cos(theta)

with the specific force f and the rates omega_m measured, and roll and pitch taken from the AHRS
(at 0.01 deg they are not worth states of their own: their noise enters the process noise). The
measurements correct it:

* DVL bottom track: (1 + k) C(delta)' (v + omega x l) (3), the lever arm l compensated (the filter is
  told it), noise sigma = hypot(scale * ``|v|``, offset) per axis; its water track the same of
  ``v - R' c``, through the water;
* pressure: (1 + e) D + b_z + xi = (p - p_atm) / (rho g), noise sigma_p / (rho g);
* AHRS heading: psi + b_h, the bias a random constant drawn per unit (observable only with GNSS);
* GNSS at the surface: N, E.

Each measurement passes a Mahalanobis gate first (robot_localization's rule: rejected when
innovation' S^-1 innovation >= threshold^2, the threshold in standard deviations); a sensor whose
readings have all been rejected for a span of time (:class:`GateSettings`' ``reacquire_span_s``) is
taken again, with its states' covariance widened to the innovation, only when the rejected readings
of that span agree with each other (:func:`readings_agree`): the filter, not the sensor, was wrong
(a long dropout, a fix after a long dead reckoning). A burst of forged readings spans no time, and
readings that scatter are outliers; neither can force the filter.

Anchored on robot_localization's EKF (its per-sensor fusion and rejection thresholds) and on
Fossen (2021, ch. 14, aided inertial navigation); robot_localization itself is not on PyPI.
"""

from __future__ import annotations

import collections
import dataclasses
import functools
import math

import numpy as np
from infante_core.errors import InputError
from infante_core.frames import body_to_ned, wrap_angle

from infante_nav import compiled_ekf
from infante_nav.wave_separation import encounter_frequency

N_STATES = 22
#: The gravity the filter computes with [m/s^2] (the plant's, config/infante_params.yaml).
GRAVITY = 9.81
#: The filter's own floor on the z-gyro bias's random walk [rad/s/sqrt(s)]: a FOG's datasheet walk
#: (5e-9) would make a bias jump (a shock) unlearnable, the heading drift away from the AHRS's and
#: the gate reject the AHRS. With 1e-6 the filter learns a jump in tens of seconds and the extra
#: heading uncertainty it costs is held down by the AHRS heading. A tuning choice, stated as one.
GYRO_BIAS_WALK_FLOOR = 1.0e-6
POS, VEL, PSI, BA, BGZ, BH = slice(0, 3), slice(3, 6), 6, slice(7, 10), 10, 11
DVL_SCALE, DVL_MISALIGNMENT = 12, slice(13, 16)
DEPTH_OFFSET, DENSITY_SCALE = 16, 17
CURRENT = slice(18, 20)
WAVE_HEAD, WAVE_RATE = 20, 21
#: The wave oscillator's damping ratio (Fossen's 0.05-0.2 for a wave spectrum's width). A tuning choice.
WAVE_DAMPING = 0.1
#: The encounter frequency's floor [rad/s]: following seas at the waves' own speed stand still.
#: The current's prior and its Gauss-Markov time constant, when the filter carries it (a DVL with water
#: track): coastal currents of tenths of a m/s that change over tens of minutes. A tuning choice.
CURRENT_SIGMA_MPS = 0.5
CURRENT_TIME_CONSTANT_S = 1800.0
#: The largest lever arm a sensor may have [m]: INFANTE is 4.5 m long; a mast or a pole may reach beyond it.
MAX_LEVER_ARM_M = 10.0
#: The states that the truth can be compared with (the NEES's): position, velocity, heading.
NAV_STATES = (0, 1, 2, 3, 4, 5, 6)
STATE_NAMES = ("north_m", "east_m", "depth_m", "u_mps", "v_mps", "w_mps", "heading_rad",
               "accel_bias_x", "accel_bias_y", "accel_bias_z", "gyro_bias_z", "ahrs_heading_bias",
               "dvl_scale_factor", "dvl_misalignment_roll", "dvl_misalignment_pitch", "dvl_misalignment_yaw",
               "depth_offset_m", "density_scale", "current_north_mps", "current_east_mps", "wave_head_m",
               "wave_head_rate_mps")


@dataclasses.dataclass(frozen=True)
class FilterNoise:
    """The sensor figures the filter is tuned to (normally the datasheet's: sensors.yaml).

    Densities per sqrt(Hz), random walks per sqrt(s); standard deviations of one reading.
    """

    imu_rate_hz: float
    gyro_noise_density: float            # rad/s/sqrt(Hz)
    gyro_bias_random_walk: float         # rad/s/sqrt(s)
    gyro_bias_initial: float             # rad/s
    accel_noise_density: float           # m/s^2/sqrt(Hz)
    accel_bias_random_walk: float        # m/s^2/sqrt(s)
    accel_bias_initial: float            # m/s^2
    roll_pitch_noise: float              # rad
    heading_noise: float                 # rad
    heading_bias: float                  # rad
    dvl_scale_noise: float               # -
    dvl_offset_noise: float              # m/s
    pressure_noise_pa: float             # Pa
    water_density: float                 # kg/m^3
    atmosphere_pa: float                 # Pa
    gnss_horizontal_noise: float         # m
    gravity: float = GRAVITY             # m/s^2
    dvl_rate_hz: float = 5.0             # Hz: how often the DVL reads (its stamps advance by 1 / rate)
    pressure_rate_hz: float = 10.0       # Hz
    gnss_rate_hz: float = 1.0            # Hz
    gnss_antenna_depth_max: float = 0.3  # m: deeper than this the antenna is under water (no fix)
    dvl_lever_arm_x: float = 0.0         # m: origin -> the DVL's transducer, body FRD (compensated)
    dvl_lever_arm_y: float = 0.0         # m
    dvl_lever_arm_z: float = 0.0         # m
    dvl_scale_factor_sigma: float = 0.0  # -: the prior of the scale-factor state (0: no calibration)
    dvl_misalignment_sigma: float = 0.0  # rad: the prior of each misalignment state (0: no calibration)
    pressure_offset_sigma_m: float = 0.0  # m: the prior of the depth-offset state (0: none)
    density_scale_sigma: float = 0.0      # -: the prior of the density-scale state (0: none)
    dvl_water_scale_noise: float = 0.0    # -: the water track's noise per unit of speed (0 and 0: no water track)
    dvl_water_offset_noise: float = 0.0   # m/s
    current_sigma_mps: float = 0.0        # m/s: the current states' prior and steady sigma (0: none)
    current_time_constant_s: float = CURRENT_TIME_CONSTANT_S  # s: their Gauss-Markov time constant
    pressure_lever_arm_x: float = 0.0    # m: origin -> the pressure port, body FRD (compensated)
    pressure_lever_arm_y: float = 0.0    # m
    pressure_lever_arm_z: float = 0.0    # m
    gnss_lever_arm_x: float = 0.0        # m: origin -> the GNSS antenna's mast, body FRD (compensated)
    gnss_lever_arm_y: float = 0.0        # m
    earth_rate: float = 0.0              # rad/s: the earth's rate the gyros read (0: told they read none)
    latitude_deg: float = 0.0            # deg: where (the datum's)
    wave_frequency_rad_s: float = 0.0    # rad/s: the sea's peak frequency the filter is told (0: no wave states)
    wave_direction_rad: float = 0.0      # rad: where the waves go (from north, clockwise)
    wave_pressure_sigma_m: float = 0.0   # m: the pressure head's standard deviation at the vehicle's depth
    wave_damping: float = WAVE_DAMPING   # -: the oscillator's damping ratio

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            signed = "lever_arm_" in field.name or field.name in ("latitude_deg", "wave_direction_rad")
            if not (isinstance(value, (int, float)) and math.isfinite(value) and (signed or value >= 0)):
                raise InputError(f"filter noise '{field.name}' must be a finite number{'' if signed else ' >= 0'}, "
                                 f"got {value!r}")
            if "lever_arm_" in field.name and abs(value) > MAX_LEVER_ARM_M:
                raise InputError(f"filter noise '{field.name}' = {value!r} m is beyond the hull's "
                                 f"{MAX_LEVER_ARM_M:g} m")
        if not -90.0 < self.latitude_deg < 90.0 or self.earth_rate > 1e-4:
            raise InputError(f"filter noise: latitude {self.latitude_deg!r} deg must be within (-90, 90) and the "
                             f"earth's rate {self.earth_rate!r} rad/s the earth's (7.29e-5) or 0")
        if self.wave_frequency_rad_s > 10.0 or not 0.0 < self.wave_damping <= 1.0:
            raise InputError(f"filter noise: a wave frequency of {self.wave_frequency_rad_s!r} rad/s (at most 10) or a "
                             f"damping ratio of {self.wave_damping!r} (in (0, 1]) is not a sea's")
        if self.dvl_scale_factor_sigma > 0.1 or self.dvl_misalignment_sigma > 0.2:
            raise InputError(f"filter noise: a DVL calibration prior of {self.dvl_scale_factor_sigma!r} (scale, at "
                             f"most 0.1) or {self.dvl_misalignment_sigma!r} rad (misalignment, at most 0.2) is not "
                             "a mounting error a small-angle calibration can take")
        for name in ("imu_rate_hz", "water_density", "gravity", "pressure_noise_pa", "heading_noise",
                     "current_time_constant_s",
                     "gnss_horizontal_noise", "dvl_rate_hz", "pressure_rate_hz", "gnss_rate_hz"):
            if getattr(self, name) <= 0:
                raise InputError(f"filter noise '{name}' must be > 0, got {getattr(self, name)!r}")

    def depth_from_pressure(self, pressure_pa: float) -> float:
        """The depth [m] an absolute pressure [Pa] means: (p - p_atm) / (rho g)."""
        return (pressure_pa - self.atmosphere_pa) / (self.water_density * self.gravity)

    @classmethod
    def from_sensor_parameters(cls, s) -> FilterNoise:
        """From :class:`infante_sim.sensors.SensorParameters` (what the datasheet says)."""
        return cls(s.imu.rate_hz, s.imu.gyro_noise_density, s.imu.gyro_bias_random_walk, s.imu.gyro_bias_initial,
                   s.imu.accel_noise_density, s.imu.accel_bias_random_walk, s.imu.accel_bias_initial,
                   s.ahrs.roll_pitch_noise, s.ahrs.heading_noise, s.ahrs.heading_bias, s.dvl.scale_noise,
                   s.dvl.offset_noise, s.pressure.noise_pa, s.pressure.water_density, s.pressure.atmosphere,
                   s.gnss.horizontal_noise, dvl_rate_hz=s.dvl.rate_hz, pressure_rate_hz=s.pressure.rate_hz,
                   gnss_rate_hz=s.gnss.rate_hz, gnss_antenna_depth_max=s.gnss.antenna_depth_max,
                   dvl_lever_arm_x=s.dvl.lever_arm_x, dvl_lever_arm_y=s.dvl.lever_arm_y,
                   dvl_lever_arm_z=s.dvl.lever_arm_z, dvl_scale_factor_sigma=s.dvl.calibration_scale_sigma,
                   dvl_misalignment_sigma=s.dvl.calibration_misalignment_sigma,
                   pressure_offset_sigma_m=math.hypot(s.pressure.bias_sigma_pa, s.pressure.atmosphere_sigma_pa)
                   / (s.pressure.water_density * GRAVITY),
                   density_scale_sigma=s.pressure.density_sigma / s.pressure.water_density,
                   dvl_water_scale_noise=s.dvl.water_track_scale_noise,
                   dvl_water_offset_noise=s.dvl.water_track_offset_noise,
                   current_sigma_mps=CURRENT_SIGMA_MPS if s.dvl.water_track_on() else 0.0,
                   pressure_lever_arm_x=s.pressure.lever_arm_x, pressure_lever_arm_y=s.pressure.lever_arm_y,
                   pressure_lever_arm_z=s.pressure.lever_arm_z, gnss_lever_arm_x=s.gnss.lever_arm_x,
                   gnss_lever_arm_y=s.gnss.lever_arm_y, earth_rate=s.imu.earth_rate,
                   latitude_deg=s.gnss.datum_latitude)

    @property
    def dvl_lever_arm(self) -> np.ndarray:
        """The DVL's lever arm [m] (body FRD), as the filter compensates it."""
        return np.array([self.dvl_lever_arm_x, self.dvl_lever_arm_y, self.dvl_lever_arm_z])


@dataclasses.dataclass(frozen=True)
class GateSettings:
    """One sensor's Mahalanobis gate and when a rejected sensor is taken again.

    ``threshold`` [standard deviations]: a reading whose innovation' S^-1 innovation is at least
    threshold^2 is rejected. ``reacquire_span_s`` [s of sim time]: a sensor whose readings have
    all been rejected for at least this long is taken again, but only if the rejected readings of
    the last ``reacquire_span_s`` agree with each other (their innovations lie on one straight line in
    time to the sensor's own noise: a chi-square test at 99.9 %) and there are at least
    :data:`REACQUIRE_MIN_READINGS` of them. A burst of readings, however many, spans no time; readings
    that scatter are outliers, not a filter that went wrong.
    """

    threshold: float
    reacquire_span_s: float

    def __post_init__(self) -> None:
        if not (isinstance(self.threshold, (int, float)) and math.isfinite(self.threshold) and self.threshold > 0):
            raise InputError(f"gate threshold must be > 0 standard deviations, got {self.threshold!r}")
        if isinstance(self.reacquire_span_s, bool) or not isinstance(self.reacquire_span_s, (int, float)) \
                or not (math.isfinite(self.reacquire_span_s) and self.reacquire_span_s > 0):
            raise InputError(f"gate reacquire_span_s must be a time > 0 s, got {self.reacquire_span_s!r}")


#: Defaults: 5 sigma for every sensor (robot_localization leaves its thresholds to the user); a
#: sensor is taken again after 5 s of rejected readings that agree (the DVL, the pressure sensor, GNSS:
#: 25, 50 and 5 or 6 readings), the AHRS heading after 1 s (100 readings).
DEFAULT_GATES = {"dvl": GateSettings(5.0, 5.0), "dvl_water": GateSettings(5.0, 5.0), "pressure": GateSettings(5.0, 5.0),
                 "heading": GateSettings(5.0, 1.0), "gnss": GateSettings(5.0, 5.0)}
#: Fewest rejected readings within the span that a re-acquisition is judged on (a line through two
#: points fits any two readings).
REACQUIRE_MIN_READINGS = 4
#: The agreement test's confidence: the rejected readings' scatter about their line, against the
#: chi-square quantile of that confidence.
REACQUIRE_CONFIDENCE = 0.999


@functools.lru_cache(maxsize=256)
def _agreement_bound(dof: int) -> float:
    """The chi-square quantile at :data:`REACQUIRE_CONFIDENCE` for ``dof`` degrees of freedom."""
    from scipy.stats import chi2

    return float(chi2.ppf(REACQUIRE_CONFIDENCE, dof))


def readings_agree(times: np.ndarray, innovations: np.ndarray, variances: np.ndarray) -> tuple[bool, np.ndarray]:
    """Whether rejected readings agree with each other, and the innovation their line gives at the last time.

    ``times`` (K,) [s], ``innovations`` (K, m), ``variances`` (K, m): each reading's noise variance per
    component (the diagonal of its R). The innovations are fitted, per component, with a straight line
    in time (least squares, weighted by 1 / variance); the readings agree when the weighted squared
    residuals sum to no more than the chi-square quantile for m (K - 2) degrees of freedom. A constant
    offset (a position jump, a sensor back after a dropout the filter drifted through) or a slow drift
    agrees; readings that scatter beyond their noise do not.

    Examples
    --------
    >>> t = np.arange(10) * 0.2
    >>> offset = np.full((10, 1), 3.0)                    # a filter 3 m off, readings 0.01 m apart
    >>> agree, now = readings_agree(t, offset, np.full((10, 1), 0.01 ** 2))
    >>> bool(agree), round(float(now[0]), 6)
    (True, 3.0)
    >>> scattered = np.array([[3.0], [-3.0]] * 5)         # two sources, 6 m apart
    >>> bool(readings_agree(t, scattered, np.full((10, 1), 0.01 ** 2))[0])
    False
    """
    K, m = innovations.shape
    if K < 3:
        return False, innovations[-1].copy()
    tau = times - times[-1]  # the fit's origin at the last reading: its intercept is the innovation now
    chi2_sum, now = 0.0, np.empty(m)
    for j in range(m):
        weight = 1.0 / variances[:, j]
        A = np.column_stack([np.ones(K), tau]) * np.sqrt(weight)[:, None]
        b = innovations[:, j] * np.sqrt(weight)
        coef, *_ = np.linalg.lstsq(A, b, rcond=None)
        residual = b - A @ coef
        chi2_sum += float(residual @ residual)
        now[j] = coef[0]
    return chi2_sum <= _agreement_bound(m * (K - 2)), now


@dataclasses.dataclass(frozen=True)
class GateCounts:
    """What one sensor's gate did: readings fused, rejected, and re-acquisitions."""

    fused: int = 0
    rejected: int = 0
    reacquired: int = 0


class NavigationFilter:
    """The EKF. Feed it :meth:`predict` with every IMU reading and the corrections as they come.

    The arithmetic of the prediction and of every correction is :mod:`infante_nav.compiled_ekf`'s.

    Parameters
    ----------
    noise : FilterNoise
        The sensor figures the filter is tuned to.
    initial_position_ned : sequence of 3 floats
        The start [m, NED]; ``initial_position_sigma_m`` its standard deviation per axis [m].
    initial_velocity_body : sequence of 3 floats
        The start's velocity [m/s, body FRD]; ``initial_velocity_sigma_mps`` likewise [m/s].
    initial_heading_rad : float
        The first AHRS heading [rad] (its bias and noise set its variance).
    time_s : float
        The filter's time at start [s].
    gates : dict, optional
        Sensor name -> :class:`GateSettings` (``dvl``, ``pressure``, ``heading``, ``gnss``).
    """

    def __init__(self, noise: FilterNoise, initial_position_ned, initial_velocity_body, initial_heading_rad: float,
                 time_s: float = 0.0, initial_position_sigma_m: float = 1.0, initial_velocity_sigma_mps: float = 0.1,
                 gates: dict[str, GateSettings] | None = None):
        p0 = np.asarray(initial_position_ned, dtype=float).reshape(-1)
        v0 = np.asarray(initial_velocity_body, dtype=float).reshape(-1)
        if p0.shape != (3,) or not np.isfinite(p0).all():
            raise InputError(f"initial_position_ned must be 3 finite numbers [m], got {initial_position_ned!r}")
        if v0.shape != (3,) or not np.isfinite(v0).all():
            raise InputError(f"initial_velocity_body must be 3 finite numbers [m/s], got {initial_velocity_body!r}")
        for name, value in (("initial_heading_rad", initial_heading_rad), ("time_s", time_s)):
            if not math.isfinite(value):
                raise InputError(f"{name} must be finite, got {value!r}")
        for name, value in (("initial_position_sigma_m", initial_position_sigma_m),
                            ("initial_velocity_sigma_mps", initial_velocity_sigma_mps)):
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"{name} must be > 0, got {value!r}")
        self.noise = noise
        self._process = compiled_ekf.process_noise_vector(noise, GYRO_BIAS_WALK_FLOOR)
        self.gates = {**DEFAULT_GATES, **(gates or {})}
        unknown = sorted(set(self.gates) - set(DEFAULT_GATES))
        if unknown:
            raise InputError(f"unknown gate(s) {unknown} (known: {sorted(DEFAULT_GATES)})")
        self.x = np.zeros(N_STATES)
        self.x[POS], self.x[VEL], self.x[PSI] = p0, v0, wrap_angle(initial_heading_rad)
        n = noise
        variances = np.zeros(N_STATES)
        variances[POS] = initial_position_sigma_m ** 2
        variances[VEL] = initial_velocity_sigma_mps ** 2
        variances[PSI] = n.heading_bias ** 2 + n.heading_noise ** 2
        variances[BA] = max(n.accel_bias_initial, 1e-6) ** 2
        variances[BGZ] = max(n.gyro_bias_initial, 1e-9) ** 2
        variances[BH] = max(n.heading_bias, 1e-6) ** 2
        variances[DVL_SCALE] = n.dvl_scale_factor_sigma ** 2  # zero: no calibration (the rows stay zero)
        variances[DVL_MISALIGNMENT] = n.dvl_misalignment_sigma ** 2
        variances[DEPTH_OFFSET] = n.pressure_offset_sigma_m ** 2  # zero: no such state (the rows stay zero)
        variances[DENSITY_SCALE] = n.density_scale_sigma ** 2
        variances[CURRENT] = n.current_sigma_mps ** 2
        if n.wave_frequency_rad_s > 0:
            variances[WAVE_HEAD] = n.wave_pressure_sigma_m ** 2
            variances[WAVE_RATE] = (n.wave_frequency_rad_s * n.wave_pressure_sigma_m) ** 2
        self.P = np.diag(variances)
        self._lever = n.dvl_lever_arm
        # the first heading is the AHRS's: its error is the bias plus the noise, the bias state's is -bias
        self.P[PSI, BH] = self.P[BH, PSI] = -n.heading_bias ** 2
        self.time = float(time_s)
        self.euler = (0.0, 0.0, float(self.x[PSI]))  # roll and pitch: the last AHRS's
        self.rate_body = np.zeros(3)  # the last bias-corrected angular rate [rad/s]
        self.counts = {name: GateCounts() for name in self.gates}
        #: per sensor, the rejected readings of the current run (time, innovation, noise variances), the last span
        self._rejected_run = {name: collections.deque() for name in self.gates}
        self._rejected_since: dict[str, float] = {}  # when each sensor's current run of rejections began [s]
        self.last_nis: dict[str, float] = {}

    # ------------------------------------------------------------------ prediction
    def predict(self, time_s: float, angular_rate, specific_force, roll_rad: float, pitch_rad: float) -> None:
        """Propagate to ``time_s`` [s] with one IMU reading (rates [rad/s], specific force [m/s^2], body FRD).

        The reading is held over the interval since the last call (the IMU's delta form);
        roll and pitch [rad] are the AHRS's at that instant.
        """
        dt = time_s - self.time
        if not (math.isfinite(dt) and dt >= 0.0):
            raise InputError(f"IMU time {time_s!r} s is before the filter's {self.time} s")
        omega_m = np.asarray(angular_rate, dtype=float)
        force = np.asarray(specific_force, dtype=float)
        phi, theta = float(roll_rad), float(pitch_rad)
        if omega_m.shape != (3,) or force.shape != (3,) or not (np.isfinite(omega_m).all() and np.isfinite(force).all()
                                                                 and math.isfinite(phi) and math.isfinite(theta)):
            raise InputError("IMU reading must be finite 3-vectors and finite roll and pitch")
        if abs(theta) > 1.4:
            raise InputError(f"AHRS pitch {theta!r} rad is beyond the filter's +/-1.4 rad (Euler singularity)")
        self.euler = (phi, theta, float(self.x[PSI]))
        if dt == 0.0:
            return
        if self.noise.wave_frequency_rad_s > 0:
            self._process[10] = self.encounter_frequency(phi, theta)
        self.rate_body = compiled_ekf.predict(self.x, self.P, omega_m, force, phi, theta, dt, self._process)
        self.time = float(time_s)
        self.euler = (phi, theta, float(self.x[PSI]))

    def encounter_frequency(self, phi: float, theta: float) -> float:
        """The waves' peak frequency as the moving vehicle meets them [rad/s]: w0 - k0 U cos(beta - course).

        ``U cos(...)`` the vehicle's velocity over ground along the waves' direction (NED, from the
        state), ``k0 = w0^2 / g`` (deep water): :func:`infante_nav.wave_separation.encounter_frequency`.
        """
        n = self.noise
        v_ned = body_to_ned((phi, theta, float(self.x[PSI])), self.x[VEL])
        return encounter_frequency(n.wave_frequency_rad_s, n.wave_direction_rad, float(v_ned[0]), float(v_ned[1]),
                                   n.gravity)

    # ------------------------------------------------------------------ corrections
    def _update(self, sensor: str, innovation: np.ndarray, H: np.ndarray, R: np.ndarray,
                widened: tuple[tuple[int, ...], ...] | None = None) -> bool:
        """One gated correction at the filter's time; True when fused (possibly after a re-acquisition).

        A rejected reading is kept (its time, innovation and noise) while the sensor's readings are
        rejected in a row; once they span the gate's ``reacquire_span_s`` and those of the last span
        agree (:func:`readings_agree`), the measured states' covariance is widened by the square of
        the innovation their line gives now, and the reading is fused: the filter, not the sensor,
        was wrong (a long dropout, a fix after a long dead reckoning). ``widened`` names, per row, the
        states a re-acquisition widens (default: those the row measures, its nonzero entries); a DVL's
        row also touches its calibration states and the gyro bias, and those are not what a dropout
        made wrong.
        """
        try:
            S_inv, nis = compiled_ekf.innovation_test(self.P, H, R, innovation)
        except np.linalg.LinAlgError:  # pragma: no cover - S is a covariance plus a positive R
            return False
        self.last_nis[sensor] = nis
        gate = self.gates[sensor]
        counts = self.counts[sensor]
        if nis >= gate.threshold ** 2:
            run = self._rejected_run[sensor]
            self._rejected_since.setdefault(sensor, self.time)
            run.append((self.time, innovation.copy(), np.diag(R).copy()))
            while self.time - run[0][0] > gate.reacquire_span_s + 1e-9:  # the last span's readings only
                run.popleft()
            spanned = self.time - self._rejected_since[sensor] >= gate.reacquire_span_s - 1e-9
            agree, now = False, innovation
            if spanned and len(run) >= REACQUIRE_MIN_READINGS:
                agree, now = readings_agree(np.array([r[0] for r in run]), np.array([r[1] for r in run]),
                                            np.array([r[2] for r in run]))
            if not agree:
                self.counts[sensor] = dataclasses.replace(counts, rejected=counts.rejected + 1)
                return False
            # re-acquisition: widen the measured states' covariance to the innovation the readings agree on
            for i, value in enumerate(now):
                states = np.nonzero(H[i])[0] if widened is None else np.array(widened[i])
                self.P[states, states] += value ** 2
            S_inv, _ = compiled_ekf.innovation_test(self.P, H, R, innovation)
            counts = dataclasses.replace(counts, reacquired=counts.reacquired + 1)
        self._rejected_run[sensor].clear()
        self._rejected_since.pop(sensor, None)
        compiled_ekf.fuse(self.x, self.P, H, R, S_inv, innovation)  # Joseph form: stays symmetric positive
        self.counts[sensor] = dataclasses.replace(counts, fused=counts.fused + 1)
        return True

    def correct_dvl(self, velocity_body, sigma_mps: float | None = None) -> bool:
        """A DVL bottom-track velocity [m/s] (the DVL's axes, reported as the body's FRD); True when fused.

        The reading is predicted by :func:`infante_nav.compiled_ekf.dvl_observation`: the lever arm
        compensated with the last bias-corrected rate, through the scale-factor and misalignment
        states. Its sigma per axis is the datasheet's ``hypot(scale |v|, offset)``, or ``sigma_mps``
        (what the reading says of itself) when that is larger: never lower than the configuration.
        """
        n = self.noise
        return self._dvl_reading("dvl", "DVL velocity", velocity_body, n.dvl_scale_noise, n.dvl_offset_noise,
                                 sigma_mps, water=False)

    def correct_water_track(self, velocity_body, sigma_mps: float | None = None) -> bool:
        """A DVL water-track velocity [m/s] (through the water, the DVL's axes as the body's); True when fused.

        Predicted as the bottom track of ``v - R' c`` (:func:`infante_nav.compiled_ekf.dvl_observation`
        with ``water``), c the current states, R at the AHRS's roll and pitch and the heading state.
        Refused (an InputError) by a filter that carries no current: it has no model of the reading.
        """
        n = self.noise
        if n.current_sigma_mps <= 0.0 or not (n.dvl_water_scale_noise > 0 or n.dvl_water_offset_noise > 0):
            raise InputError("a water-track reading, but the filter is told of no water track (sensors.dvl."
                             "water_track_scale_noise and water_track_offset_noise are 0)")
        return self._dvl_reading("dvl_water", "DVL water-track velocity", velocity_body, n.dvl_water_scale_noise,
                                 n.dvl_water_offset_noise, sigma_mps, water=True)

    def _dvl_reading(self, sensor: str, what: str, velocity_body, scale_noise: float, offset_noise: float,
                     sigma_mps: float | None, water: bool) -> bool:
        """A DVL velocity (bottom or water track) checked, its sigma floored at the datasheet's, and fused.

        A re-acquisition widens the velocity only: the row also touches the calibration states and
        the gyro bias, which a dropout did not make wrong.
        """
        z = np.asarray(velocity_body, dtype=float).reshape(-1)
        if z.shape != (3,) or not np.isfinite(z).all():
            raise InputError(f"{what} must be 3 finite numbers [m/s], got {velocity_body!r}")
        sigma = math.hypot(scale_noise * float(np.linalg.norm(z)), offset_noise)
        if sigma_mps is not None and math.isfinite(sigma_mps):
            sigma = max(sigma, float(sigma_mps))
        phi, theta, _ = self.euler
        predicted, H = compiled_ekf.dvl_observation(self.x, self.rate_body, self._lever, phi, theta, water)
        return self._update(sensor, z - predicted, H, np.eye(3) * max(sigma, 1e-4) ** 2, widened=((3,), (4,), (5,)))

    def correct_pressure(self, pressure_pa: float, sigma_pa: float | None = None) -> bool:
        """An absolute pressure [Pa]; its depth (p - p_atm) / (rho g) = (1 + e) D + b_z corrects D. True when fused.

        Its sigma is the datasheet's, or ``sigma_pa`` (what the reading says) when that is larger.
        """
        if not math.isfinite(pressure_pa):
            raise InputError(f"pressure must be finite [Pa], got {pressure_pa!r}")
        n = self.noise
        rho_g = n.water_density * n.gravity
        depth = n.depth_from_pressure(pressure_pa)
        # the port's depth: the origin's and the lever arm turned by the AHRS's roll and pitch
        port = self.x[2] + body_to_ned((self.euler[0], self.euler[1], 0.0), (n.pressure_lever_arm_x,
                                                                             n.pressure_lever_arm_y,
                                                                             n.pressure_lever_arm_z))[2]
        H = np.zeros((1, N_STATES))
        H[0, 2] = 1.0 + self.x[DENSITY_SCALE]
        H[0, DEPTH_OFFSET] = 1.0
        H[0, DENSITY_SCALE] = port
        H[0, WAVE_HEAD] = 1.0 if n.wave_frequency_rad_s > 0 else 0.0
        predicted = (1.0 + self.x[DENSITY_SCALE]) * port + self.x[DEPTH_OFFSET] + self.x[WAVE_HEAD]
        sigma = n.pressure_noise_pa
        if sigma_pa is not None and math.isfinite(sigma_pa):
            sigma = max(sigma, float(sigma_pa))
        variance = (sigma / rho_g) ** 2
        return self._update("pressure", np.array([depth - predicted]), H, np.array([[variance]]), widened=((2,),))

    def correct_heading(self, heading_rad: float) -> bool:
        """The AHRS heading [rad] (its own bias included). True when fused."""
        if not math.isfinite(heading_rad):
            raise InputError(f"AHRS heading must be finite [rad], got {heading_rad!r}")
        H = np.zeros((1, N_STATES))
        H[0, PSI] = H[0, BH] = 1.0
        innovation = wrap_angle(heading_rad - self.x[PSI] - self.x[BH])
        return self._update("heading", np.array([innovation]), H, np.array([[self.noise.heading_noise ** 2]]))

    def correct_gnss(self, north_m: float, east_m: float, sigma_m: float | None = None) -> bool:
        """A GNSS fix as a NED offset from the datum [m]; its sigma per axis the datasheet's, or ``sigma_m`` if larger.

        A fix can say it is worse than the datasheet, never better: a message that claims 1 cm is
        taken at the configured figure.
        """
        floor = self.noise.gnss_horizontal_noise
        sigma = floor if sigma_m is None else max(floor, float(sigma_m))
        if not (math.isfinite(north_m) and math.isfinite(east_m) and math.isfinite(sigma) and sigma > 0):
            raise InputError(f"GNSS fix must be finite with a sigma > 0, got ({north_m!r}, {east_m!r}, {sigma!r})")
        # the antenna's position: the origin's and the mast turned by the attitude (the heading a state)
        n = self.noise
        mast = body_to_ned((self.euler[0], self.euler[1], float(self.x[PSI])), (n.gnss_lever_arm_x,
                                                                                n.gnss_lever_arm_y, 0.0))
        H = np.zeros((2, N_STATES))
        H[0, 0] = H[1, 1] = 1.0
        H[0, PSI], H[1, PSI] = -mast[1], mast[0]  # d(R l)/dpsi = e_z x (R l)
        predicted = self.x[0:2] + np.array(mast[0:2])
        return self._update("gnss", np.array([north_m, east_m]) - predicted, H, np.eye(2) * sigma ** 2,
                            widened=((0,), (1,)))

    # ------------------------------------------------------------------ outputs
    @property
    def sigmas(self) -> np.ndarray:
        """The standard deviation of every state (22)."""
        return np.sqrt(np.clip(np.diag(self.P), 0.0, None))

    def nees(self, truth_nav: np.ndarray) -> float:
        """E' P^-1 e over the navigation states (position, velocity, heading: 7), ``truth_nav`` in that order."""
        idx = list(NAV_STATES)
        e = self.x[idx] - np.asarray(truth_nav, dtype=float)
        e[6] = wrap_angle(e[6])
        return float(e @ np.linalg.solve(self.P[np.ix_(idx, idx)], e))
