"""Navigation sensor models of INFANTE: IMU with an AHRS, DVL, pressure, GNSS (pure numpy, no rclpy).

Each model takes the true quantities it senses (from the simulator's state) and returns what
the sensor reports, with the noise, biases and failures of its grade; parameters, units and
provenance are in ``config/sensors.yaml``. Every model draws from its own seeded generator,
so a run is reproducible sensor by sensor.

Frames and units: body frame FRD at the centre of gravity (the sensors are taken there,
aligned with it), world NED, depth positive down; rates [rad/s], specific force [m/s^2],
velocities [m/s], pressure [Pa], latitude and longitude [deg].

Noise conventions (IEEE Std 952 / 1293 style, as datasheets quote them):

* white noise of density N [unit/sqrt(Hz)] sampled at interval dt has standard deviation
  N / sqrt(dt) per sample;
* a bias random walk of K [unit/sqrt(s)] adds a N(0, K^2 dt) step each sample, so its variance
  grows as K^2 t; the turn-on bias is drawn once per run (N(0, b0^2) per axis).

The accelerometer measures specific force, f = a - g in the body frame: level and at rest it
reads (0, 0, -g) in FRD (the reaction that holds it up).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from infante_core.errors import InfanteError
from infante_core.frames import body_to_ned, geodetic_from_ned, ned_from_geodetic, ned_to_body

from infante_sim.dvl_beams import altitude_and_lock
from infante_sim.params import config_file

DEFAULT_SENSORS_FILE = Path(__file__).resolve().parent.parent / "config" / "sensors.yaml"


class SensorConfigError(InfanteError, ValueError):
    """A sensor parameter missing, unknown or out of range; the message names it."""


@dataclasses.dataclass(frozen=True)
class ImuParameters:
    """Gyro and accelerometer noise densities, bias random walks and turn-on biases (units in sensors.yaml).

    Off by default (the seed's cases fly without them): the earth's rate the gyros read
    (``earth_rate`` [rad/s], 7.292115e-5 when on; at the datum's latitude), the scale factors' spreads
    (``gyro_scale_factor_sigma``, ``accel_scale_factor_sigma`` [-], drawn per axis per run), and the
    gyros' bias instability (the Allan deviation's floor ``gyro_bias_instability`` [rad/s], a
    first-order Gauss-Markov bias of sigma floor / 0.6185 and correlation time
    ``gyro_bias_correlation_s`` [s], whose Allan deviation peaks at that floor near 1.89 times it).
    """

    rate_hz: float
    gyro_noise_density: float
    gyro_bias_random_walk: float
    gyro_bias_initial: float
    accel_noise_density: float
    accel_bias_random_walk: float
    accel_bias_initial: float
    earth_rate: float = 0.0
    gyro_scale_factor_sigma: float = 0.0
    accel_scale_factor_sigma: float = 0.0
    gyro_bias_instability: float = 0.0
    gyro_bias_correlation_s: float = 0.0


@dataclasses.dataclass(frozen=True)
class AhrsParameters:
    """The attitude solution's roll/pitch and heading noise and its heading bias [rad]."""

    roll_pitch_noise: float
    heading_noise: float
    heading_bias: float


@dataclasses.dataclass(frozen=True)
class DvlParameters:
    """Rate [Hz], noise as a fraction of speed and an offset [m/s], bottom-lock altitude [m], and the errors.

    The errors are those a real unit's calibration estimates, off by default (as the seed's cases need
    them): a scale factor [-], the misalignment to the IMU (roll, pitch, yaw of the DVL's axes in the
    body's [rad]), the lever arm from the origin to the transducer (body FRD [m]), and the sound speed
    the transducer assumes less the water's (``sound_speed_error``, [m/s]; ``sound_speed`` the water's).
    """

    rate_hz: float
    scale_noise: float
    offset_noise: float
    bottom_lock_range: float
    scale_factor: float = 0.0
    misalignment_roll: float = 0.0
    misalignment_pitch: float = 0.0
    misalignment_yaw: float = 0.0
    lever_arm_x: float = 0.0
    lever_arm_y: float = 0.0
    lever_arm_z: float = 0.0
    sound_speed_error: float = 0.0
    sound_speed: float = 1500.0
    #: What a filter given these parameters is told of the unit before its calibration: the standard
    #: deviation of its scale factor [-] and of each misalignment angle [rad] (0: the filter carries no
    #: calibration states, as before they existed). Not the unit's errors: the uncertainty about them.
    calibration_scale_sigma: float = 0.0
    calibration_misalignment_sigma: float = 0.0
    #: Water track (the velocity through the water layer below, the current taken out of it), each DVL
    #: ping beside the bottom track and through the same errors: its noise as a fraction of speed [-] and
    #: an offset [m/s]; 0 and 0: the unit gives none (as the seed's cases fly).
    water_track_scale_noise: float = 0.0
    water_track_offset_noise: float = 0.0
    #: Over a seabed map: the beams' angle from the unit's axis [rad] and the altitude's noise, a fraction of it
    beam_angle: float = 0.5236
    altitude_noise: float = 0.01

    def water_track_on(self) -> bool:
        """Whether the unit gives a water-track velocity."""
        return self.water_track_scale_noise > 0.0 or self.water_track_offset_noise > 0.0

    @property
    def scale_gain(self) -> float:
        """What the unit multiplies a velocity by: (1 + scale factor) times its sound speed over the water's."""
        return (1.0 + self.scale_factor) * ((self.sound_speed + self.sound_speed_error) / self.sound_speed)

    def errors_on(self) -> bool:
        """Whether any error beyond the noise is configured."""
        return any((self.scale_factor, self.misalignment_roll, self.misalignment_pitch, self.misalignment_yaw,
                    self.lever_arm_x, self.lever_arm_y, self.lever_arm_z, self.sound_speed_error))


@dataclasses.dataclass(frozen=True)
class PressureParameters:
    """Rate [Hz], full scale [Pa] and accuracy as a fraction of it, water density [kg/m^3], atmosphere [Pa].

    ``water_density`` and ``atmosphere`` are what the depth is computed with (the filter assumes them);
    the unit's errors, off by default: the sensor's offset ``bias_pa`` [Pa], and the water's density and
    the day's atmosphere less the assumed ones (``density_error`` [kg/m^3], ``atmosphere_error`` [Pa]).
    What a filter given these parameters is told of those errors (the prior of its depth-offset and
    density-scale states; 0: it carries none): ``bias_sigma_pa``, ``density_sigma``,
    ``atmosphere_sigma_pa``.
    """

    rate_hz: float
    full_scale: float
    accuracy_of_full_scale: float
    water_density: float
    atmosphere: float
    bias_pa: float = 0.0
    density_error: float = 0.0
    atmosphere_error: float = 0.0
    bias_sigma_pa: float = 0.0
    density_sigma: float = 0.0
    atmosphere_sigma_pa: float = 0.0
    #: where the sensor's port is, from the origin (body FRD [m]): it reads the depth there
    lever_arm_x: float = 0.0
    lever_arm_y: float = 0.0
    lever_arm_z: float = 0.0

    @property
    def noise_pa(self) -> float:
        """Standard deviation of one reading [Pa]."""
        return self.full_scale * self.accuracy_of_full_scale


@dataclasses.dataclass(frozen=True)
class GnssParameters:
    """Rate [Hz], horizontal noise [m], deepest antenna depth with a fix [m], datum [deg].

    ``lever_arm_x``, ``lever_arm_y``: where the antenna's mast stands, from the origin (body FRD [m]): the
    fix is of the antenna (its height is ``antenna_depth_max``'s business: the origin's depth it emerges at).
    """

    rate_hz: float
    horizontal_noise: float
    antenna_depth_max: float
    datum_latitude: float
    datum_longitude: float
    lever_arm_x: float = 0.0
    lever_arm_y: float = 0.0


@dataclasses.dataclass(frozen=True)
class SensorParameters:
    """Every sensor's parameters (see ``config/sensors.yaml`` for units and provenance)."""

    imu: ImuParameters
    ahrs: AhrsParameters
    dvl: DvlParameters
    pressure: PressureParameters
    gnss: GnssParameters


_SECTIONS = {"imu": ImuParameters, "ahrs": AhrsParameters, "dvl": DvlParameters, "pressure": PressureParameters,
             "gnss": GnssParameters}
#: Entries that may be negative (the GNSS datum); every other one must be >= 0, and rates > 0.
_SIGNED = {"datum_latitude", "datum_longitude", "scale_factor", "misalignment_roll", "misalignment_pitch",
           "misalignment_yaw", "lever_arm_x", "lever_arm_y", "lever_arm_z", "sound_speed_error", "bias_pa",
           "density_error", "atmosphere_error"}


def default_sensors_file() -> Path:
    """The sensor file: beside the source tree, else in the installed share directory."""
    try:
        return config_file(DEFAULT_SENSORS_FILE.name)
    except FileNotFoundError as exc:  # pragma: no cover - only without the source tree
        raise SensorConfigError(str(exc)) from exc


def load_sensor_parameters(path: str | Path | None = None) -> SensorParameters:
    """Load and validate a sensor file; raises SensorConfigError naming the entry."""
    path = Path(path) if path is not None else default_sensors_file()
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise SensorConfigError(f"sensor file {path} cannot be read: {' '.join(str(exc).split())}") from exc
    return sensor_parameters_from_document(document, str(path))


def entry_number(where: str, entry: Any) -> float:
    """A configuration entry's value: a mapping with value, unit and source, the value a finite number.

    SensorConfigError naming ``where`` and what is wrong otherwise (the sensors' and the spreads' files).
    """
    if not isinstance(entry, dict) or not {"value", "unit", "source"} <= set(entry):
        raise SensorConfigError(f"{where} needs value, unit and source, got {entry!r}")
    value = entry["value"]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SensorConfigError(f"{where} = {value!r} is not a finite number")
    return float(value)


def sensor_parameters_from_document(document: Any, origin: str = "<document>") -> SensorParameters:
    """Sensor parameters from a parsed YAML document; raises SensorConfigError naming the entry."""
    if not isinstance(document, dict) or not isinstance(document.get("sensors"), dict):
        raise SensorConfigError(f"{origin}: needs a 'sensors' mapping")
    sensors = document["sensors"]
    unknown = sorted(set(sensors) - set(_SECTIONS))
    if unknown:
        raise SensorConfigError(f"{origin}: unknown sensor section(s) {unknown} (known: {sorted(_SECTIONS)})")
    built = {}
    for section, cls in _SECTIONS.items():
        entries = sensors.get(section)
        if not isinstance(entries, dict):
            raise SensorConfigError(f"{origin}: sensors.{section} is missing or not a mapping")
        names = [f.name for f in dataclasses.fields(cls)]
        extra = sorted(set(entries) - set(names))
        if extra:
            raise SensorConfigError(f"{origin}: sensors.{section}: unknown entr(ies) {extra} (known: {names})")
        values = {}
        optional = {f.name for f in dataclasses.fields(cls) if f.default is not dataclasses.MISSING}
        for name in names:
            where = f"{origin}: sensors.{section}.{name}"
            entry = entries.get(name)
            if entry is None and name in optional:  # an error model left out: off (its default)
                continue
            value = entry_number(where, entry)
            if name not in _SIGNED and value < 0 or name == "rate_hz" and value <= 0:
                raise SensorConfigError(f"{where} = {value!r} {entry['unit']} must be "
                                        f"{'> 0' if name == 'rate_hz' else '>= 0'}")
            values[name] = float(value)
        built[section] = cls(**values)
    return SensorParameters(**built)


@dataclasses.dataclass(frozen=True)
class ImuReading:
    """Angular rate [rad/s] and specific force [m/s^2] (body FRD), and the AHRS's Euler angles [rad]."""

    angular_rate: np.ndarray
    specific_force: np.ndarray
    euler: np.ndarray


def specific_force(acceleration_body: np.ndarray, roll: float, pitch: float, gravity: float = 9.81) -> np.ndarray:
    """F = a - g in the body frame FRD [m/s^2]; ``acceleration_body`` the kinematic acceleration a.

    >>> specific_force(np.zeros(3), 0.0, 0.0).tolist()
    [0.0, 0.0, -9.81]
    """
    g_body = gravity * np.array([-math.sin(pitch), math.cos(pitch) * math.sin(roll),
                                 math.cos(pitch) * math.cos(roll)])
    return np.asarray(acceleration_body, dtype=float) - g_body


#: The peak of a first-order Gauss-Markov process's Allan deviation over its sigma (at 1.89 correlation times).
GAUSS_MARKOV_ALLAN_PEAK = 0.6185
#: The earth's rotation rate [rad/s] (WGS 84).
EARTH_RATE_RAD_S = 7.292115e-5


class ImuModel:
    """A strapdown IMU (gyros and accelerometers) with an AHRS attitude solution.

    ``latitude_deg`` where the earth's rate is read (when the parameters have it on).
    """

    def __init__(self, imu: ImuParameters, ahrs: AhrsParameters, seed: int = 0, latitude_deg: float = 0.0):
        self.p, self.ahrs = imu, ahrs
        self.rng = np.random.default_rng(seed)
        self.gyro_bias = self.rng.normal(0.0, imu.gyro_bias_initial, 3)
        self.accel_bias = self.rng.normal(0.0, imu.accel_bias_initial, 3)
        self.heading_bias = float(self.rng.normal(0.0, ahrs.heading_bias))
        self.dt = 1.0 / imu.rate_hz
        if imu.gyro_bias_instability > 0 and not imu.gyro_bias_correlation_s > 0:
            raise SensorConfigError(f"sensors.imu.gyro_bias_correlation_s = {imu.gyro_bias_correlation_s!r} s must be "
                                    "> 0 with a bias instability")
        # the errors beyond the seed's, from their own generator: the noise draws above stay as they were
        extra = np.random.default_rng([seed, 2])
        self.gyro_scale = extra.normal(0.0, imu.gyro_scale_factor_sigma, 3)
        self.accel_scale = extra.normal(0.0, imu.accel_scale_factor_sigma, 3)
        self._instability_sigma = imu.gyro_bias_instability / GAUSS_MARKOV_ALLAN_PEAK
        self.gyro_bias_gm = extra.normal(0.0, self._instability_sigma, 3)
        self._extra = extra
        lat = math.radians(latitude_deg)
        self.earth_ned = np.array([imu.earth_rate * math.cos(lat), 0.0, -imu.earth_rate * math.sin(lat)])

    def step_gyro_bias(self, amount_rad_s: np.ndarray) -> None:
        """Add a step to the gyro biases [rad/s] (a fault: the bias jumps, as after a shock)."""
        self.gyro_bias = self.gyro_bias + np.asarray(amount_rad_s, dtype=float)

    def measure(self, angular_rate: np.ndarray, acceleration_body: np.ndarray, euler: np.ndarray,
                gravity: float = 9.81) -> ImuReading:
        """One reading from the true body rates [rad/s], acceleration [m/s^2] and Euler angles [rad].

        The biases walk by one sample interval (1 / rate_hz) first.
        """
        p, dt, rng = self.p, self.dt, self.rng
        self.gyro_bias = self.gyro_bias + rng.normal(0.0, p.gyro_bias_random_walk * math.sqrt(dt), 3)
        self.accel_bias = self.accel_bias + rng.normal(0.0, p.accel_bias_random_walk * math.sqrt(dt), 3)
        roll, pitch, yaw = (float(v) for v in euler)
        true_rate = np.asarray(angular_rate, dtype=float)
        true_force = specific_force(acceleration_body, roll, pitch, gravity)
        if p.earth_rate or p.gyro_scale_factor_sigma or p.accel_scale_factor_sigma or p.gyro_bias_instability:
            if p.earth_rate:  # the gyros read the body's rate in inertial space: the earth's turned into the body
                true_rate = true_rate + np.array(ned_to_body((roll, pitch, yaw), self.earth_ned))
            true_rate = true_rate * (1.0 + self.gyro_scale)
            true_force = true_force * (1.0 + self.accel_scale)
            if self._instability_sigma > 0:
                a = math.exp(-dt / p.gyro_bias_correlation_s)
                self.gyro_bias_gm = a * self.gyro_bias_gm + self._extra.normal(
                    0.0, self._instability_sigma * math.sqrt(1.0 - a * a), 3)
                true_rate = true_rate + self.gyro_bias_gm
        rate = true_rate + self.gyro_bias + rng.normal(0.0, p.gyro_noise_density / math.sqrt(dt), 3)
        force = true_force + self.accel_bias + rng.normal(0.0, p.accel_noise_density / math.sqrt(dt), 3)
        a = self.ahrs
        # roll and heading wrapped to (-pi, pi] as an AHRS gives them (exact for an angle already inside)
        attitude = np.array([math.remainder(roll + rng.normal(0.0, a.roll_pitch_noise), 2 * math.pi),
                             pitch + rng.normal(0.0, a.roll_pitch_noise),
                             math.remainder(yaw + self.heading_bias + rng.normal(0.0, a.heading_noise), 2 * math.pi)])
        return ImuReading(rate, force, attitude)


class DvlModel:
    """Bottom-track velocity in the body frame; no reading above its range or in a dropout."""

    def __init__(self, params: DvlParameters, seed: int = 0, dropouts: tuple[tuple[float, float], ...] = ()):
        self.p = params
        if not params.sound_speed > 0.0 or not params.sound_speed + params.sound_speed_error > 0.0:
            raise SensorConfigError(f"sensors.dvl.sound_speed = {params.sound_speed!r} m/s (with sound_speed_error "
                                    f"{params.sound_speed_error!r}) must leave both sound speeds > 0")
        self.rng = np.random.default_rng(seed)
        self.water_rng = np.random.default_rng([seed, 1])  # its own: the bottom track's draws stay as they were
        self.dropouts = tuple((float(a), float(b)) for a, b in dropouts)
        for a, b in self.dropouts:
            if not (math.isfinite(a) and math.isfinite(b) and a < b):
                raise SensorConfigError(f"DVL dropout ({a}, {b}) s must be a finite start before its end")

    def has_lock(self, t: float, altitude_m: float) -> bool:
        """Bottom lock at time ``t`` [s] at ``altitude_m`` above the bottom [m]."""
        in_dropout = any(a <= t < b for a, b in self.dropouts)
        return (not in_dropout) and math.isfinite(altitude_m) and 0.0 < altitude_m <= self.p.bottom_lock_range

    def sigma(self, velocity_body: np.ndarray) -> float:
        """Standard deviation of each axis of a reading [m/s]: scale times speed, and the offset."""
        speed = float(np.linalg.norm(velocity_body))
        return math.hypot(self.p.scale_noise * speed, self.p.offset_noise)

    def measure(self, t: float, velocity_body: np.ndarray, altitude_m: float,
                angular_rate_body: np.ndarray | None = None) -> np.ndarray | None:
        """The velocity over the bottom [m/s] (body FRD), or None without bottom lock.

        With the error models on (:meth:`DvlParameters.errors_on`): the transducer's velocity (the
        origin's plus the angular rate [rad/s] times the lever arm) in the DVL's misaligned axes,
        scaled by (1 + scale factor) and by the sound speed the unit assumes over the water's
        (a Doppler velocity is proportional to the sound speed), then reported as if its axes were
        the body's (as an uncalibrated unit is).
        """
        if not self.has_lock(t, altitude_m):
            return None
        v = np.asarray(velocity_body, dtype=float)
        if self.p.errors_on():
            v = self.error_model(v, angular_rate_body)
        return v + self.rng.normal(0.0, self.sigma(v), 3)

    def water_sigma(self, velocity_body: np.ndarray) -> float:
        """Standard deviation of each axis of a water-track reading [m/s]."""
        speed = float(np.linalg.norm(velocity_body))
        return math.hypot(self.p.water_track_scale_noise * speed, self.p.water_track_offset_noise)

    def measure_water(self, velocity_water_body: np.ndarray, angular_rate_body: np.ndarray | None = None
                      ) -> np.ndarray | None:
        """The water track: the velocity through the water [m/s] (body FRD), through the unit's errors.

        None when the unit gives no water track. Bottom lock is not needed (a dropout is the bottom's).
        """
        if not self.p.water_track_on():
            return None
        v = np.asarray(velocity_water_body, dtype=float)
        if self.p.errors_on():
            v = self.error_model(v, angular_rate_body)
        return v + self.water_rng.normal(0.0, self.water_sigma(v), 3)

    def error_model(self, velocity_body: np.ndarray, angular_rate_body: np.ndarray | None = None) -> np.ndarray:
        """The reading's systematic part: the true body velocity [m/s] through the unit's errors (no noise)."""
        p = self.p
        v = np.asarray(velocity_body, dtype=float)
        if angular_rate_body is not None:
            v = v + np.cross(np.asarray(angular_rate_body, dtype=float), (p.lever_arm_x, p.lever_arm_y, p.lever_arm_z))
        cr, sr = math.cos(p.misalignment_roll), math.sin(p.misalignment_roll)
        cp, sp = math.cos(p.misalignment_pitch), math.sin(p.misalignment_pitch)
        cy, sy = math.cos(p.misalignment_yaw), math.sin(p.misalignment_yaw)
        # the DVL's axes are the body's turned by (roll, pitch, yaw), ZYX: a vector's DVL components are R^T v
        rotation = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                             [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                             [-sp, cp * sr, cp * cr]])
        return p.scale_gain * (rotation.T @ v)


class PressureModel:
    """Absolute pressure [Pa] at the vehicle's depth; optional bursts of outliers (a fault)."""

    def __init__(self, params: PressureParameters, seed: int = 0, gravity: float = 9.81,
                 outliers: tuple[tuple[float, int, float], ...] = ()):
        self.p, self.gravity = params, gravity
        self.rng = np.random.default_rng(seed)
        self.outliers = []  # [start time [s], readings left, offset [m]]
        for start, count, offset in outliers:
            if not (math.isfinite(start) and int(count) == count and count > 0 and math.isfinite(offset)):
                raise SensorConfigError(f"pressure outlier burst ({start}, {count}, {offset}) needs a finite start, "
                                        "a positive whole count and a finite offset")
            self.outliers.append([float(start), int(count), float(offset)])

    def pressure_at(self, depth_m: float) -> float:
        """The true pressure at ``depth_m`` [Pa]: p_atm + rho g z, the day's atmosphere and the water's density."""
        p = self.p
        return p.atmosphere + p.atmosphere_error + (p.water_density + p.density_error) * self.gravity * depth_m

    def depth_from(self, pressure_pa: float) -> float:
        """The depth [m] a pressure reading means (the inverse of :meth:`pressure_at`)."""
        return (pressure_pa - self.p.atmosphere) / (self.p.water_density * self.gravity)

    def port_offset(self, euler) -> tuple[float, float, float]:
        """Where the sensor's port is from the origin [m, NED]: its lever arm turned by the attitude [rad]."""
        p = self.p
        if not (p.lever_arm_x or p.lever_arm_y or p.lever_arm_z):
            return (0.0, 0.0, 0.0)
        return body_to_ned(euler, (p.lever_arm_x, p.lever_arm_y, p.lever_arm_z))

    def measure(self, t: float, depth_m: float, wave_pressure_pa: float = 0.0) -> float:
        """One reading [Pa] at time ``t`` [s]; an active outlier burst adds its offset for its count.

        ``depth_m`` the port's depth (:meth:`port_offset`); ``wave_pressure_pa`` the waves' dynamic
        pressure there (linear theory), added as the water gives it.
        """
        offset = 0.0
        for burst in self.outliers:
            if t >= burst[0] and burst[1] > 0:
                offset, burst[1] = burst[2], burst[1] - 1
                break
        return self.pressure_at(depth_m + offset) + wave_pressure_pa + self.p.bias_pa + float(
            self.rng.normal(0.0, self.p.noise_pa))


class GnssModel:
    """A position fix at the surface only (the antenna out of the water), as latitude and longitude."""

    def __init__(self, params: GnssParameters, seed: int = 0):
        self.p = params
        self.rng = np.random.default_rng(seed)

    def to_geodetic(self, north_m: float, east_m: float) -> tuple[float, float]:
        """Latitude and longitude [deg] of a NED offset from the datum (flat Earth, fine over kilometres)."""
        return geodetic_from_ned(north_m, east_m, self.p.datum_latitude, self.p.datum_longitude)

    def to_ned(self, latitude_deg: float, longitude_deg: float) -> tuple[float, float]:
        """The NED offset [m] of a latitude and longitude from the datum (the inverse of :meth:`to_geodetic`)."""
        return ned_from_geodetic(latitude_deg, longitude_deg, self.p.datum_latitude, self.p.datum_longitude)

    def measure(self, north_m: float, east_m: float, depth_m: float,
                euler: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[float, float] | None:
        """(latitude, longitude) [deg] of the antenna with the fix's noise, or None when it is under water.

        ``north_m``, ``east_m``, ``depth_m`` the origin's; the antenna's mast is the lever arm turned by the
        attitude ``euler`` (roll, pitch, heading [rad]).
        """
        if not (math.isfinite(depth_m) and depth_m <= self.p.antenna_depth_max):
            return None
        if self.p.lever_arm_x or self.p.lever_arm_y:
            offset = body_to_ned(euler, (self.p.lever_arm_x, self.p.lever_arm_y, 0.0))
            north_m, east_m = north_m + offset[0], east_m + offset[1]
        sigma = self.p.horizontal_noise
        return self.to_geodetic(north_m + float(self.rng.normal(0.0, sigma)),
                                east_m + float(self.rng.normal(0.0, sigma)))


#: The largest gyro bias jump a fault may inject [rad/s] (beyond it the gyro is broken, not biased).
MAX_GYRO_BIAS_STEP_RAD_S = 0.1


@dataclasses.dataclass(frozen=True)
class SensorFaults:
    """Faults a scenario injects, sim time [s].

    ``dvl_dropouts``: (start, end) intervals without bottom lock; ``pressure_outliers``: (start,
    count, offset [m]) bursts; ``gyro_bias_steps``: (time, x, y, z [rad/s]) jumps of the gyro biases.
    """

    dvl_dropouts: tuple[tuple[float, float], ...] = ()
    pressure_outliers: tuple[tuple[float, int, float], ...] = ()
    gyro_bias_steps: tuple[tuple[float, float, float, float], ...] = ()

    def __post_init__(self) -> None:
        # the one check of the faults, whoever gives them (a scenario, the node's parameters)
        for step in self.gyro_bias_steps:
            if len(step) != 4 or not all(math.isfinite(float(v)) for v in step):
                raise SensorConfigError(f"gyro bias step {step!r} must be (time [s], x, y, z [rad/s]), all finite")
            if max(abs(float(v)) for v in step[1:]) > MAX_GYRO_BIAS_STEP_RAD_S:
                raise SensorConfigError(f"gyro bias step {list(step[1:])} rad/s is beyond "
                                        f"{MAX_GYRO_BIAS_STEP_RAD_S:g} rad/s (a broken gyro, not a bias)")


@dataclasses.dataclass(frozen=True)
class SensorReadings:
    """What the sensors report at one instant ``time`` [s]; None for a sensor that has no reading then.

    ``dvl`` body velocity over the bottom [m/s]; ``pressure_pa`` [Pa]; ``gnss`` (latitude, longitude) [deg];
    ``dvl_water`` the DVL's water track, body velocity through the water [m/s]; ``altitude_m`` the DVL's
    altitude above the seabed [m] (over a seabed map, with bottom lock; None otherwise).
    """

    time: float
    imu: ImuReading
    dvl: np.ndarray | None = None
    pressure_pa: float | None = None
    gnss: tuple[float, float] | None = None
    dvl_water: np.ndarray | None = None
    altitude_m: float | None = None


def _period_steps(rate_hz: float, dt: float, name: str) -> int:
    ratio = 1.0 / (rate_hz * dt)
    steps = int(round(ratio))
    if steps < 1 or abs(ratio - steps) > 1e-6:
        raise SensorConfigError(f"sensors.{name}.rate_hz = {rate_hz} Hz is not the step's rate {1.0 / dt} Hz "
                                "divided by a whole number")
    return steps


class SensorSuite:
    """Every navigation sensor of the vehicle, sampled from the simulator's true state at their rates.

    ``seed`` seeds each sensor's own generator (seed, seed + 1, ...); ``water_depth_m`` sets the
    DVL's altitude (water depth minus vehicle depth; infinite: no bottom in range), or ``seabed`` (an
    :class:`infante_sim.seabed.Seabed`) does, through the four beams (:mod:`infante_sim.dvl_beams`:
    bottom lock with three of them in range, the altitude reported with its noise). The IMU
    samples at every step of ``dt`` [s] (its rate must be the step's); the others at their rates,
    a whole number of steps apart.
    """

    def __init__(self, params: SensorParameters, dt: float, seed: int = 0, faults: SensorFaults | None = None,
                 water_depth_m: float = 100.0, gravity: float = 9.81, waves=None, seabed=None):
        if not (math.isfinite(water_depth_m) or water_depth_m == math.inf) or water_depth_m <= 0:
            raise SensorConfigError(f"water_depth_m must be > 0 m, got {water_depth_m!r}")
        self.params, self.dt, self.gravity = params, float(dt), gravity
        self.faults = faults or SensorFaults()
        self.water_depth_m = float(water_depth_m)
        if _period_steps(params.imu.rate_hz, dt, "imu") != 1:
            raise SensorConfigError(f"sensors.imu.rate_hz = {params.imu.rate_hz} Hz must be the step's rate "
                                    f"{1.0 / dt} Hz")
        self.every = {"dvl": _period_steps(params.dvl.rate_hz, dt, "dvl"),
                      "pressure": _period_steps(params.pressure.rate_hz, dt, "pressure"),
                      "gnss": _period_steps(params.gnss.rate_hz, dt, "gnss")}
        self.imu = ImuModel(params.imu, params.ahrs, seed, params.gnss.datum_latitude)
        self.dvl = DvlModel(params.dvl, seed + 1, self.faults.dvl_dropouts)
        self.pressure = PressureModel(params.pressure, seed + 2, gravity, self.faults.pressure_outliers)
        self.gnss = GnssModel(params.gnss, seed + 3)
        self._steps_to_apply = sorted(self.faults.gyro_bias_steps)
        self.waves = waves  # an infante_sim.waves.WaveField: the pressure sensor reads its dynamic pressure
        self.seabed = seabed
        self.altitude_rng = np.random.default_rng([seed, 3])  # its own: the other sensors' draws stay as they were
        self._previous_water_velocity: np.ndarray | None = None

    def sample(self, step_index: int, time_s: float, state, current_body) -> SensorReadings:
        """The readings after simulator step ``step_index`` (0 at the start), at ``time_s`` [s].

        ``state`` the simulator's 16 states (water-relative body velocity in 6:9), ``current_body``
        the current in the body frame [m/s]. The IMU's acceleration is the velocity's change over
        the last step (what a delta-velocity IMU integrates) plus omega x v.
        """
        s = np.asarray(state, dtype=float)
        euler, v_water, rates = s[3:6], s[6:9], s[9:12]
        while self._steps_to_apply and self._steps_to_apply[0][0] <= time_s:
            _, bx, by, bz = self._steps_to_apply.pop(0)
            self.imu.step_gyro_bias(np.array([bx, by, bz]))
        previous = self._previous_water_velocity if self._previous_water_velocity is not None else v_water
        self._previous_water_velocity = v_water.copy()
        r = rates
        acceleration = (v_water - previous) / self.dt + np.array(
            [r[1] * v_water[2] - r[2] * v_water[1], r[2] * v_water[0] - r[0] * v_water[2],
             r[0] * v_water[1] - r[1] * v_water[0]])  # + omega x v
        imu = self.imu.measure(rates, acceleration, euler, self.gravity)
        v_ground = v_water + np.asarray(current_body, dtype=float)
        dvl = pressure = gnss = water = None
        altitude_reading = None
        if step_index % self.every["dvl"] == 0:
            if self.seabed is None:
                altitude = self.water_depth_m - float(s[2])
            else:
                altitude, altitude_reading = self._beams(s)
            dvl = self.dvl.measure(time_s, v_ground, altitude, rates)
            water = self.dvl.measure_water(v_water, rates)
            if dvl is None:
                altitude_reading = None
        if step_index % self.every["pressure"] == 0:
            offset = self.pressure.port_offset(tuple(float(v) for v in euler))
            port_depth = float(s[2]) + offset[2]
            wave = 0.0 if self.waves is None else self.waves.pressure(time_s, float(s[0]) + offset[0],
                                                                       float(s[1]) + offset[1], port_depth)
            pressure = self.pressure.measure(time_s, port_depth, wave)
        if step_index % self.every["gnss"] == 0:
            gnss = self.gnss.measure(float(s[0]), float(s[1]), float(s[2]), tuple(float(v) for v in euler))
        return SensorReadings(time_s, imu, dvl, pressure, gnss, water, altitude_reading)

    def _beams(self, s: np.ndarray) -> tuple[float, float | None]:
        """Over the seabed: the altitude bottom lock is judged on (NaN without three beams) and the reading."""
        p = self.params.dvl
        euler = tuple(float(v) for v in s[3:6])
        transducer = np.asarray(s[0:3], dtype=float) + np.asarray(
            body_to_ned(euler, (p.lever_arm_x, p.lever_arm_y, p.lever_arm_z)))
        altitude, lock, _ = altitude_and_lock(self.seabed, transducer, euler, p.bottom_lock_range, p.beam_angle)
        if not lock:
            return math.nan, None
        return altitude, altitude * (1.0 + p.altitude_noise * float(self.altitude_rng.standard_normal()))
