"""A navigation unit's errors drawn from their spreads, and what the filter is told of them (pure, no rclpy).

``config/sensor_spreads.yaml`` gives the spreads (1 sigma) of a DVL's errors before calibration and
where its transducer is mounted, and of the pressure depth's (the sensor's offset, the water's density
and the day's atmosphere against those assumed). :func:`dispersed_sensors` draws one unit (its scale factor, its three
misalignment angles, its sound-speed error, its lever arm as built: the drawing's plus the survey's
error) from a seed; :func:`filter_sensors` is what the navigation filter is told: the drawing's lever
arm, and, when it carries calibration states, the spreads as their prior (the sound speed's folded
into the scale factor's: a Doppler velocity is proportional to the sound speed, so the two are one
factor to the filter).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from infante_sim.params import config_file
from infante_sim.sensors import SensorConfigError, SensorParameters, entry_number

#: Each section's entries: the file's name -> (the field, the largest magnitude it may take; beyond them a
#: small-angle calibration is not what the unit needs).
_ENTRIES = {"scale_factor": ("scale_factor", 0.05), "misalignment": ("misalignment", 0.1),
            "sound_speed_error": ("sound_speed_error", 100.0), "lever_arm_x": ("lever_arm_x", 5.0),
            "lever_arm_y": ("lever_arm_y", 5.0), "lever_arm_z": ("lever_arm_z", 5.0),
            "lever_arm_survey": ("lever_arm_survey", 0.5)}
_PRESSURE_ENTRIES = {"bias_pa": ("pressure_bias_pa", 1.0e5), "density_error": ("density_error", 50.0),
                     "atmosphere_error": ("atmosphere_error", 1.0e4)}
_IMU_ENTRIES = {"earth_rate": ("earth_rate", 1.0e-4), "gyro_scale_factor": ("gyro_scale_factor", 0.01),
                "accel_scale_factor": ("accel_scale_factor", 0.01),
                "gyro_bias_instability": ("gyro_bias_instability", 1.0e-4),
                "gyro_bias_correlation_s": ("gyro_bias_correlation_s", 1.0e5)}
_SIGNED = {"lever_arm_x", "lever_arm_y", "lever_arm_z"}


@dataclasses.dataclass(frozen=True)
class ErrorSpreads:
    """A unit's error spreads (1 sigma) and its DVL's mounting.

    The DVL's scale [-], misalignment per axis [rad] and sound speed [m/s]; its lever arm as drawn
    [m] (body FRD) and the survey's error per axis [m]; the pressure depth's spreads.
    """

    scale_factor: float
    misalignment: float
    sound_speed_error: float
    lever_arm_x: float
    lever_arm_y: float
    lever_arm_z: float
    lever_arm_survey: float

    #: the pressure depth's spreads: the sensor's offset [Pa], the density [kg/m^3], the atmosphere [Pa]
    pressure_bias_pa: float = 0.0
    density_error: float = 0.0
    atmosphere_error: float = 0.0
    #: the IMU's: the earth's rate [rad/s], scale factors [-], the gyros' bias instability [rad/s] and its
    #: correlation time [s]
    earth_rate: float = 0.0
    gyro_scale_factor: float = 0.0
    accel_scale_factor: float = 0.0
    gyro_bias_instability: float = 0.0
    gyro_bias_correlation_s: float = 0.0

    @property
    def lever_arm(self) -> tuple[float, float, float]:
        """The drawing's lever arm [m] (body FRD)."""
        return (self.lever_arm_x, self.lever_arm_y, self.lever_arm_z)

    def scale_prior(self, sound_speed_mps: float) -> float:
        """The scale factor's prior as the filter takes it [-]: the scale's and the sound speed's, combined."""
        return math.hypot(self.scale_factor, self.sound_speed_error / sound_speed_mps)


def load_error_spreads(path: str | Path | None = None) -> ErrorSpreads:
    """The spreads file's DVL section; SensorConfigError naming the entry when it cannot be used."""
    path = Path(path) if path is not None else config_file("sensor_spreads.yaml")
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise SensorConfigError(f"spreads file {path} cannot be read: {' '.join(str(exc).split())}") from exc
    return error_spreads_from_document(document, str(path))


def error_spreads_from_document(document: Any, origin: str = "<document>") -> ErrorSpreads:
    """:class:`ErrorSpreads` from a parsed document; SensorConfigError naming the entry and its value.

    ``spreads.dvl`` holds every DVL entry; ``spreads.pressure`` may leave any out (that spread: none).
    """
    sections = document.get("spreads") if isinstance(document, dict) else None
    if not isinstance(sections, dict) or not isinstance(sections.get("dvl"), dict):
        raise SensorConfigError(f"{origin}: needs a 'spreads.dvl' mapping")
    values = {}
    for section, entries, required in (("dvl", _ENTRIES, True), ("pressure", _PRESSURE_ENTRIES, False),
                                       ("imu", _IMU_ENTRIES, False)):
        given = sections.get(section, {})
        if not isinstance(given, dict):
            raise SensorConfigError(f"{origin}: spreads.{section} must be a mapping, got {given!r}")
        unknown = sorted(set(given) - set(entries))
        if unknown:
            raise SensorConfigError(f"{origin}: spreads.{section}: unknown entr(ies) {unknown} "
                                    f"(known: {list(entries)})")
        for name, (field, limit) in entries.items():
            if name not in given and not required:
                continue
            where = f"{origin}: spreads.{section}.{name}"
            value = entry_number(where, given.get(name))
            low = -limit if name in _SIGNED else 0.0
            if not low <= value <= limit:
                raise SensorConfigError(f"{where} = {value!r} {given[name]['unit']} is outside [{low:g}, {limit:g}]")
            values[field] = value
    return ErrorSpreads(**values)


def dispersed_sensors(base: SensorParameters, spreads: ErrorSpreads, seed: int) -> SensorParameters:
    """``base`` with one DVL drawn from ``spreads`` (the same seed, the same unit).

    Scale factor, misalignment (three angles), sound-speed error: normal, zero mean, the spreads'
    sigmas; the lever arm: the drawing's plus the survey's error per axis. The generator is the seed's
    own (``seed + 1000``), apart from the sensors' noise generators.
    """
    rng = np.random.default_rng(seed + 1000)
    scale = float(rng.normal(0.0, spreads.scale_factor))
    roll, pitch, yaw = (float(v) for v in rng.normal(0.0, spreads.misalignment, 3))
    sound = float(rng.normal(0.0, spreads.sound_speed_error))
    lever = np.array(spreads.lever_arm) + rng.normal(0.0, spreads.lever_arm_survey, 3)
    dvl = dataclasses.replace(base.dvl, scale_factor=scale, misalignment_roll=roll, misalignment_pitch=pitch,
                              misalignment_yaw=yaw, sound_speed_error=sound, lever_arm_x=float(lever[0]),
                              lever_arm_y=float(lever[1]), lever_arm_z=float(lever[2]))
    bias, density, atmosphere = (float(v) for v in rng.normal(
        0.0, (spreads.pressure_bias_pa, spreads.density_error, spreads.atmosphere_error)))
    pressure = dataclasses.replace(base.pressure, bias_pa=bias, density_error=density, atmosphere_error=atmosphere)
    # the IMU's scale factors and instability are drawn by its own model from these sigmas, with the run's seed
    imu = dataclasses.replace(base.imu, earth_rate=spreads.earth_rate,
                              gyro_scale_factor_sigma=spreads.gyro_scale_factor,
                              accel_scale_factor_sigma=spreads.accel_scale_factor,
                              gyro_bias_instability=spreads.gyro_bias_instability,
                              gyro_bias_correlation_s=spreads.gyro_bias_correlation_s)
    return dataclasses.replace(base, dvl=dvl, pressure=pressure, imu=imu)


def filter_sensors(base: SensorParameters, spreads: ErrorSpreads | None, calibration_states: bool,
                   dispersed: bool) -> SensorParameters:
    """What the filter is told of a unit.

    ``base``'s datasheet, its lever arm (the spreads' drawing when the unit is ``dispersed`` from them)
    and, with ``calibration_states``, the spreads as the prior of its DVL and pressure states.
    """
    dvl = base.dvl
    if dispersed:
        if spreads is None:
            raise SensorConfigError("a dispersed unit needs the spreads it is drawn from (sensor_spreads.yaml)")
        dvl = dataclasses.replace(dvl, lever_arm_x=spreads.lever_arm_x, lever_arm_y=spreads.lever_arm_y,
                                  lever_arm_z=spreads.lever_arm_z)
    if calibration_states:
        if spreads is None:
            raise SensorConfigError("calibration states need the spreads they start from (sensor_spreads.yaml)")
        dvl = dataclasses.replace(dvl, calibration_scale_sigma=spreads.scale_prior(dvl.sound_speed),
                                  calibration_misalignment_sigma=spreads.misalignment)
    pressure = base.pressure
    if calibration_states:
        pressure = dataclasses.replace(pressure, bias_sigma_pa=spreads.pressure_bias_pa,
                                       density_sigma=spreads.density_error,
                                       atmosphere_sigma_pa=spreads.atmosphere_error)
    # what the filter is told of the unit is the datasheet, never the unit's own errors
    dvl = dataclasses.replace(dvl, scale_factor=0.0, misalignment_roll=0.0, misalignment_pitch=0.0,
                              misalignment_yaw=0.0, sound_speed_error=0.0)
    pressure = dataclasses.replace(pressure, bias_pa=0.0, density_error=0.0, atmosphere_error=0.0)
    imu = base.imu
    if dispersed:  # the earth's rate is told (the latitude is known); the scale factors and instability are not
        imu = dataclasses.replace(imu, earth_rate=spreads.earth_rate)
    imu = dataclasses.replace(imu, gyro_scale_factor_sigma=0.0, accel_scale_factor_sigma=0.0,
                              gyro_bias_instability=0.0, gyro_bias_correlation_s=0.0)
    return dataclasses.replace(base, dvl=dvl, pressure=pressure, imu=imu)
