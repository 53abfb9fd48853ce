"""The navigation filter fed sensor by sensor, and its estimate as the controllers take it (no rclpy).

:class:`Navigator` wraps :class:`~infante_nav.ekf.NavigationFilter`: it converts each sensor's
reading to what the filter corrects (a GNSS fix to a NED offset from the datum, a pressure in
Pa as it is), refuses a reading it cannot take (non-finite, older than the filter's time)
with a counted reason instead of an exception, and gives the estimate as an
:class:`~infante_core.samples.OdometrySample`, the type the autopilots read.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from infante_core.errors import InputError
from infante_core.frames import ned_from_geodetic
from infante_core.samples import OdometrySample

from infante_nav.ekf import PSI, FilterNoise, GateSettings, NavigationFilter

#: Largest step between two IMU readings the filter predicts over [s]: a stamp further ahead is refused
#: (one far-future stamp would otherwise move the filter there and every true reading after it would be
#: "old"); after REACQUIRE_IMU_AFTER such readings in a row the IMU's time is taken as it is (a real gap).
MAX_IMU_GAP_S = 1.0
REACQUIRE_IMU_AFTER = 50
#: What a reading may be and still be physically possible for INFANTE: a finite value beyond these is a
#: broken sensor or a forged message, refused before the filter sees it (the gates judge the rest).
MAX_RATE_RAD_S = 10.0          # a 4.5 m hull does not turn at 570 deg/s
MAX_SPECIFIC_FORCE_M_S2 = 100.0  # 10 g
MAX_DVL_SPEED_MPS = 10.0       # twice the plant family's top speed, and more
#: A sensor's stamps advance at its rate: a reading stamped less than this share of the sensor's period
#: after the last one taken is refused (a second reading of one instant, a burst of them).
MIN_PERIOD_SHARE = 0.5
#: How many standard deviations of the estimated depth the GNSS antenna may be taken to be above its
#: estimate: a fix is taken only while the estimate puts the antenna within reach of the surface.
GNSS_DEPTH_SIGMAS = 3.0


class Navigator:
    """The estimator as a node or a closed loop drives it.

    ``datum`` (latitude, longitude) [deg] of the NED origin, for GNSS fixes; ``on_refusal(sensor,
    reason)``, when given, is told of every refused reading (a node logs it).
    """

    def __init__(self, noise: FilterNoise, datum: tuple[float, float], initial_position_ned, initial_velocity_body,
                 initial_heading_rad: float, time_s: float = 0.0, initial_position_sigma_m: float = 1.0,
                 initial_velocity_sigma_mps: float = 0.1, gates: dict[str, GateSettings] | None = None,
                 on_refusal=None):
        lat, lon = (float(v) for v in datum)
        if not (math.isfinite(lat) and -90.0 < lat < 90.0 and math.isfinite(lon)):
            raise InputError(f"GNSS datum must be a finite latitude in (-90, 90) deg and longitude, got {datum!r}")
        self.datum = (lat, lon)
        self.filter = NavigationFilter(noise, initial_position_ned, initial_velocity_body, initial_heading_rad,
                                       time_s, initial_position_sigma_m, initial_velocity_sigma_mps, gates)
        self.refused: collections.Counter[str] = collections.Counter()
        self.last_refusal = ""
        self._imu_jumps_in_a_row = 0
        self._imu_at_start = True  # the first reading may carry the filter's start time
        #: each aiding sensor's last stamp taken [s] and its period [s] (1 / its rate)
        self._last_stamp: dict[str, float] = {}
        self._period = {"dvl": 1.0 / noise.dvl_rate_hz, "dvl_water": 1.0 / noise.dvl_rate_hz,
                        "pressure": 1.0 / noise.pressure_rate_hz,
                        "gnss": 1.0 / noise.gnss_rate_hz}
        self._on_refusal = on_refusal

    def _refuse(self, sensor: str, reason: str) -> bool:
        self.refused[sensor] += 1
        self.last_refusal = f"{sensor}: {reason}"
        if self._on_refusal is not None:
            self._on_refusal(sensor, reason)
        return False

    # ------------------------------------------------------------------ inputs, one per sensor
    def imu(self, time_s: float, angular_rate, specific_force, euler) -> bool:
        """An IMU reading with its AHRS attitude (roll, pitch, heading [rad]): predict, then fuse the heading."""
        if not math.isfinite(time_s) or time_s < self.filter.time:
            return self._refuse("imu", f"stamp {time_s!r} s is before the filter's {self.filter.time} s")
        if time_s == self.filter.time and not self._imu_at_start:
            return self._refuse("imu", f"a second reading for the instant {time_s:.3f} s (one per stamp)")
        self._imu_at_start = False
        if time_s - self.filter.time > MAX_IMU_GAP_S:
            self._imu_jumps_in_a_row += 1
            if self._imu_jumps_in_a_row < REACQUIRE_IMU_AFTER:
                return self._refuse("imu", f"stamp {time_s:.3f} s is {time_s - self.filter.time:.3f} s ahead of the "
                                           f"filter's {self.filter.time:.3f} s (at most {MAX_IMU_GAP_S:g} s)")
        self._imu_jumps_in_a_row = 0
        roll, pitch, heading = (float(v) for v in euler)
        rate, force = np.asarray(angular_rate, dtype=float), np.asarray(specific_force, dtype=float)
        if rate.shape == (3,) and np.isfinite(rate).all() and np.max(np.abs(rate)) > MAX_RATE_RAD_S:
            return self._refuse("imu", f"angular rate {rate.tolist()} rad/s is beyond {MAX_RATE_RAD_S:g} rad/s")
        if force.shape == (3,) and np.isfinite(force).all() and np.linalg.norm(force) > MAX_SPECIFIC_FORCE_M_S2:
            return self._refuse("imu", f"specific force {force.tolist()} m/s^2 is beyond "
                                       f"{MAX_SPECIFIC_FORCE_M_S2:g} m/s^2")
        try:
            self.filter.predict(time_s, angular_rate, specific_force, roll, pitch)
        except InputError as exc:
            return self._refuse("imu", str(exc))
        if math.isfinite(heading):
            self.filter.correct_heading(heading)
        else:
            self._refuse("heading", f"heading {heading!r} is not finite")
        return True

    def dvl(self, time_s: float, velocity_body, sigma_mps: float | None = None) -> bool:
        """A DVL bottom-track velocity [m/s] (body FRD), its stated sigma [m/s] if any; True when fused."""
        return self._velocity("dvl", time_s, velocity_body, lambda z: self.filter.correct_dvl(z, sigma_mps))

    def dvl_water(self, time_s: float, velocity_body, sigma_mps: float | None = None) -> bool:
        """A DVL water-track velocity [m/s] (body FRD, through the water), its stated sigma if any; True when fused."""
        return self._velocity("dvl_water", time_s, velocity_body,
                              lambda z: self.filter.correct_water_track(z, sigma_mps))

    def _velocity(self, sensor: str, time_s: float, velocity_body, correct) -> bool:
        """A DVL velocity refused beyond :data:`MAX_DVL_SPEED_MPS`, else corrected at its instant."""
        v = np.asarray(velocity_body, dtype=float)
        if v.shape == (3,) and np.isfinite(v).all() and np.linalg.norm(v) > MAX_DVL_SPEED_MPS:
            return self._refuse(sensor, f"velocity {v.tolist()} m/s is beyond {MAX_DVL_SPEED_MPS:g} m/s")
        return self._correct(sensor, time_s, correct, velocity_body)

    def pressure(self, time_s: float, pressure_pa: float, sigma_pa: float | None = None) -> bool:
        """An absolute pressure [Pa], its stated sigma [Pa] if any; True when fused."""
        if not (math.isfinite(pressure_pa) and 0.0 < pressure_pa < 1.0e8):
            return self._refuse("pressure", f"pressure {pressure_pa!r} Pa is outside (0, 1e8)")
        return self._correct("pressure", time_s, lambda p: self.filter.correct_pressure(p, sigma_pa), pressure_pa)

    def gnss(self, time_s: float, latitude_deg: float, longitude_deg: float, sigma_m: float | None = None) -> bool:
        """A GNSS fix (latitude, longitude [deg]) and its stated sigma [m]; True when fused.

        Refused while the estimate puts the antenna under water: deeper than the antenna's
        ``gnss_antenna_depth_max`` by more than :data:`GNSS_DEPTH_SIGMAS` of the depth's standard
        deviation (a fix cannot come from there; a forged one would move the estimate).
        """
        if not (math.isfinite(latitude_deg) and math.isfinite(longitude_deg) and abs(latitude_deg) <= 90.0):
            return self._refuse("gnss", f"fix ({latitude_deg!r}, {longitude_deg!r}) deg is not a position")
        f = self.filter
        depth, sigma_depth = float(f.x[2]), math.sqrt(max(float(f.P[2, 2]), 0.0))
        reach = f.noise.gnss_antenna_depth_max + GNSS_DEPTH_SIGMAS * sigma_depth
        if depth > reach:
            return self._refuse("gnss", f"a fix while the estimate puts the antenna {depth:.2f} m deep (at most "
                                        f"{reach:.2f} m: {f.noise.gnss_antenna_depth_max:g} m + "
                                        f"{GNSS_DEPTH_SIGMAS:g} sigma)")
        north, east = ned_from_geodetic(latitude_deg, longitude_deg, *self.datum)
        return self._correct("gnss", time_s, lambda ne: self.filter.correct_gnss(ne[0], ne[1], sigma_m), (north, east))

    def _correct(self, sensor: str, time_s: float, correct, value) -> bool:
        # a reading is fused at the filter's time: it must be of that instant (one IMU interval late at most)
        late = self.filter.time - time_s
        if not math.isfinite(time_s) or late > 1.0 / self.filter.noise.imu_rate_hz + 1e-9 or late < -1e-9:
            return self._refuse(sensor, f"stamp {time_s!r} s is not the filter's instant {self.filter.time} s")
        last = self._last_stamp.get(sensor)
        if last is not None and time_s - last < MIN_PERIOD_SHARE * self._period[sensor] - 1e-9:
            return self._refuse(sensor, f"stamp {time_s:.3f} s is {time_s - last:.3f} s after the last reading taken "
                                        f"({last:.3f} s); the sensor reads every {self._period[sensor]:g} s")
        self._last_stamp[sensor] = time_s
        try:
            return correct(value)
        except InputError as exc:
            return self._refuse(sensor, str(exc))

    def feed(self, readings) -> None:
        """All of one instant's readings (an :class:`infante_sim.sensors.SensorReadings`), IMU first."""
        t = readings.time
        self.imu(t, readings.imu.angular_rate, readings.imu.specific_force, readings.imu.euler)
        if readings.dvl is not None:
            self.dvl(t, readings.dvl)
        if readings.dvl_water is not None:
            self.dvl_water(t, readings.dvl_water)
        if readings.pressure_pa is not None:
            self.pressure(t, readings.pressure_pa)
        if readings.gnss is not None:
            self.gnss(t, *readings.gnss)

    # ------------------------------------------------------------------ output
    def odometry(self, water_speed_mps: float | None = None) -> OdometrySample:
        """The estimate as the autopilots read it (NED/FRD; rates the bias-corrected gyro's)."""
        f = self.filter
        x = f.x
        p, q, r = (float(v) for v in f.rate_body)
        return OdometrySample(f.time, float(x[0]), float(x[1]), float(x[2]), f.euler[0], f.euler[1], float(x[PSI]),
                              float(x[3]), float(x[4]), float(x[5]), p, q, r, water_speed_mps)

    def pose_twist_covariance(self) -> tuple[np.ndarray, np.ndarray]:
        """The 6x6 pose (N, E, D, roll, pitch, heading) and twist (u, v, w, p, q, r) covariances, NED/FRD.

        Roll and pitch, and the rates, are not states: their variances are the AHRS's and the
        gyro's figures (the filter takes them as measured).
        """
        f, n = self.filter, self.filter.noise
        pose = np.zeros((6, 6))
        idx = [0, 1, 2]
        pose[np.ix_(idx, idx)] = f.P[np.ix_(idx, idx)]
        pose[0:3, 5] = pose[5, 0:3] = f.P[0:3, PSI]
        pose[3, 3] = pose[4, 4] = n.roll_pitch_noise ** 2
        pose[5, 5] = f.P[PSI, PSI]
        twist = np.zeros((6, 6))
        twist[0:3, 0:3] = f.P[3:6, 3:6]
        rate_var = n.gyro_noise_density ** 2 * n.imu_rate_hz
        twist[3, 3] = twist[4, 4] = twist[5, 5] = rate_var
        twist[5, 5] += f.P[10, 10]
        return pose, twist
