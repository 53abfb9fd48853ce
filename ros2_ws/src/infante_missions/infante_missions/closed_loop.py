"""Closed-loop runs on the pure core: simulator + guidance + autopilot, no ROS (no rclpy).

The same loop the ROS stack runs in lockstep, without the middleware: for tuning, fast
tests and Monte Carlo. The autopilot acts every ``autopilot.sample_time_s`` (a multiple of
the simulator step) on the measurement at that instant, and its command is held.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from infante_core.errors import InputError
from infante_core.frames import wrap_angle
from infante_core.samples import ActuatorSample, OdometrySample
from infante_nav.consistency import navigation_metrics
from infante_nav.ekf import FilterNoise
from infante_nav.navigator import Navigator

from infante_control.guidance.core import Guidance
from infante_missions.metrics import first_lap_length, run_metrics
from infante_missions.scenario import initial_position_error
from infante_sim.compiled_model import plant_kind
from infante_sim.sensors import SensorFaults, SensorParameters, SensorSuite, load_sensor_parameters
from infante_sim.simulator import Simulator


def autopilot_measurement(sim: Simulator) -> OdometrySample:
    """What an autopilot node is given: navigation, the depth sensor's depth, the speed log's speed.

    The speed is the forward speed through the water (the schedule's variable). The yaw is
    wrapped to (-pi, pi], as a node gets it through the odometry's quaternion (the
    simulator's own yaw keeps counting the laps of a circle).
    """
    m = sim.measure()
    sample = m.odometry().with_depth(m.depth).with_water_speed(m.nu_water[0])
    return dataclasses.replace(sample, psi=wrap_angle(sample.psi))


@dataclasses.dataclass(frozen=True)
class FinUpset:
    """A foreign command on one fin: ``fin`` held at ``value_rad`` from ``start_s`` for ``duration_s``.

    While it lasts it overrides the autopilot's command to that fin at every simulator step (as
    a second publisher at the simulator's rate would); the other fins stay the autopilot's.
    """

    fin: str  # "bow" | "stern" | "rudder"
    value_rad: float
    start_s: float
    duration_s: float

    def active(self, t: float) -> bool:
        """True while the upset holds the fin at sim time ``t`` [s]."""
        return self.start_s <= t < self.start_s + self.duration_s


_FIN_INDEX = {"bow": 0, "stern": 1, "rudder": 2}


_COLUMNS = {"odometry": ("t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"),
            "setpoint": ("t", "depth_m", "pitch_rad", "heading_rad", "surge_speed_mps", "cross_track_error_m",
                         "along_track_m", "los_target_north_m", "los_target_east_m", "path_leg", "yaw_rate_ff_rad_s",
                         "target_s_m", "target_speed_mps", "along_track_error_m", "target_cross_track_m"),
            "command": ("t", "bow", "stern", "rudder", "thrust"),
            "actuators": ("t", "bow", "stern", "rudder", "thrust"),
            "status": ("t", "solve_time_us", "iterations", "max_slack", "fallback")}


def _command_and_record(sim: Simulator, autopilot, meas: OdometrySample, setpoint, t: float, s, sp_rows: list,
                        cmd_rows: list, status: list) -> None:
    """One autopilot instant: its command to the simulator, and the setpoint, command and status recorded."""
    command = autopilot.step(meas, setpoint, ActuatorSample(t, s[12], s[13], s[14], s[15], "sim"))
    sim.apply_command((command.bow, command.stern, command.rudder, command.thrust))
    sp_rows.append((t, setpoint.depth_m, setpoint.pitch_rad, setpoint.heading_rad, setpoint.surge_speed_mps,
                    setpoint.cross_track_error_m, setpoint.along_track_m, setpoint.los_target_north_m,
                    setpoint.los_target_east_m, setpoint.path_leg, setpoint.yaw_rate_ff_rad_s, setpoint.target_s_m,
                    setpoint.target_speed_mps, setpoint.along_track_error_m, setpoint.target_cross_track_m))
    cmd_rows.append((t, command.bow, command.stern, command.rudder, command.thrust))
    status.append((t, command.solve_time_us, command.iterations,
                   command.max_slack if math.isfinite(command.max_slack) else 0.0,
                   1.0 if command.mode != "tracking" else 0.0))


def _steps_and_period(sim: Simulator, autopilot, duration_s: float) -> tuple[int, int]:
    ratio = autopilot.sample_time_s / sim.dt
    every = int(round(ratio))
    if every < 1 or abs(ratio - every) > 1e-9:
        raise InputError(f"autopilot period {autopilot.sample_time_s} s is not a multiple of the step {sim.dt} s")
    return int(round(duration_s / sim.dt)), every


@dataclasses.dataclass(frozen=True)
class NavigationSetup:
    """Flying on the estimate: the sensors (what they are, their faults, the sea floor) and the filter's start.

    ``sensors`` the vehicle's sensors (None: ``config/sensors.yaml``); ``filter_sensors`` the
    figures the filter is tuned to (None: the same, as when the datasheet is right);
    ``water_depth_m`` the sea floor's depth [m] (the DVL's altitude); ``seed`` the sensors' and
    the initial error's; ``initial_position_sigma_m`` the start's uncertainty per axis [m], from
    which the filter's initial error is drawn.
    """

    sensors: SensorParameters | None = None
    filter_sensors: SensorParameters | None = None
    faults: SensorFaults = SensorFaults()
    water_depth_m: float = 100.0
    seed: int = 0
    initial_position_sigma_m: float = 1.0
    initial_velocity_sigma_mps: float = 0.05
    gates: dict | None = None  # sensor -> infante_nav.ekf.GateSettings (the filter's defaults otherwise)
    #: the sea (an infante_sim.waves.WaveField) whose dynamic pressure the pressure sensor reads, and
    #: whether the filter is told of it (its wave states at the sea's peak frequency and direction)
    waves: object | None = None
    wave_filter: bool = False
    wave_direction_rad: float = 0.0
    #: with the wave filter, the controllers' wave separator's settings beyond the sea's
    #: (infante_nav.wave_separation.SeparationSettings' fields; None: its defaults)
    wave_separation: dict | None = None
    #: the seabed (an infante_sim.seabed.Seabed: the DVL's beams range to it, in place of water_depth_m)
    #: and the altitude mode flown over it (infante_control.guidance.altitude.AltitudeSettings; None: depth)
    seabed: object | None = None
    altitude: object | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.initial_position_sigma_m) and self.initial_position_sigma_m > 0):
            raise InputError("navigation initial_position_sigma_m must be > 0 m, "
                             f"got {self.initial_position_sigma_m!r}")
        if not (math.isfinite(self.initial_velocity_sigma_mps) and self.initial_velocity_sigma_mps > 0):
            raise InputError("navigation initial_velocity_sigma_mps must be > 0 m/s, "
                             f"got {self.initial_velocity_sigma_mps!r}")


def run(sim: Simulator, autopilot, guidance: Guidance, duration_s: float, upset: FinUpset | None = None,
        reference: bool | None = None, navigation: NavigationSetup | None = None) -> dict:
    """Run for ``duration_s`` [s]; returns series dicts and metrics (like a bag would give).

    The autopilot is given the measured fin positions (``actuators``) with every measurement, as
    the nodes are; ``upset`` overrides one fin for a while (see :class:`FinUpset`).

    The loop advances the simulator from one autopilot instant to the next in one compiled call
    (:meth:`Simulator.advance`: the steps and their readings as arrays) and builds the
    autopilot's typed sample only at its instants. ``reference=True`` runs the loop as it was
    written first (typed objects at every simulator step), as does an ``upset`` (it acts at every
    step); the default is the reference loop only when ``INFANTE_PLANT=python`` selects the
    reference path. Both give the same series to the last bit (tested).
    """
    if navigation is not None:
        return _run_estimated(sim, autopilot, guidance, duration_s, navigation)
    if reference is None:
        reference = plant_kind() == "python"
    if reference:
        return _run_reference(sim, autopilot, guidance, duration_s, upset)
    steps, every = _steps_and_period(sim, autopilot, duration_s)
    if upset is not None:  # the foreign command acts at every simulator step: the step-by-step loop
        return _run_reference(sim, autopilot, guidance, duration_s, upset)
    sp_rows, cmd_rows, status = [], [], []
    s = sim.state
    m = sim.measure_flat()
    # the true states and the readings at t = 0, then a block per advance
    state_blocks, reading_blocks = [np.array([s], dtype=float)], [np.array([m], dtype=float)]
    k = 0
    while True:
        # the instant k: what autopilot_measurement gives (the depth sensor's z, the speed log's speed, yaw wrapped)
        t = m[0]
        meas = OdometrySample(t, m[1], m[2], m[13], m[4], m[5], wrap_angle(m[6]), m[7], m[8], m[9],
                              m[10], m[11], m[12], m[14])
        # the crab over ground, and the sample (the Lyapunov follower flies on it)
        setpoint = guidance.update(t, meas.x, meas.y, math.atan2(meas.v, meas.u), meas.u, measurement=meas)
        _command_and_record(sim, autopilot, meas, setpoint, t, s, sp_rows, cmd_rows, status)
        n = min(every, steps - k)
        if n <= 0:
            break
        states, readings = sim.advance(n)  # the steps to the next instant, each with its reading
        state_blocks.append(states)
        reading_blocks.append(readings)
        k += n
        if n < every:  # the run ends between two instants
            break
        s, m = sim.state, tuple(readings[-1].tolist())
    states, readings = np.vstack(state_blocks), np.vstack(reading_blocks)
    # the odometry: time, the true pose, the sensed velocities and rates; the actuators: time, the fins and thrust
    odometry = np.column_stack([readings[:, 0], states[:, :6], readings[:, 7:13]])
    actuators = np.column_stack([readings[:, 0], states[:, 12:16]])
    return _series_and_metrics(sim, guidance, {"odometry": odometry, "setpoint": sp_rows, "command": cmd_rows,
                                               "actuators": actuators, "status": status})


def _run_reference(sim: Simulator, autopilot, guidance: Guidance, duration_s: float,
                   upset: FinUpset | None) -> dict:
    """The loop as first written: a typed measurement per simulator step (the benchmarks' baseline)."""
    steps, every = _steps_and_period(sim, autopilot, duration_s)
    odo, sp_rows, cmd_rows, act_rows, status = [], [], [], [], []
    for k in range(steps + 1):
        meas = autopilot_measurement(sim)
        s = sim.state
        odo.append((meas.time, s[0], s[1], s[2], s[3], s[4], s[5], meas.u, meas.v, meas.w,
                    meas.p, meas.q, meas.r))
        act_rows.append((meas.time, s[12], s[13], s[14], s[15]))
        if k % every == 0:
            # the crab over ground, and the forward speed it is read at
            setpoint = guidance.update(meas.time, meas.x, meas.y, math.atan2(meas.v, meas.u), meas.u,
                                       measurement=meas)
            _command_and_record(sim, autopilot, meas, setpoint, meas.time, s, sp_rows, cmd_rows, status)
        if upset is not None and upset.active(meas.time):
            foreign = list(sim.command)
            foreign[_FIN_INDEX[upset.fin]] = upset.value_rad
            sim.apply_command(foreign)  # after it, the foreign command holds until the autopilot's next
        if k < steps:
            sim.step()
    return _series_and_metrics(sim, guidance, {"odometry": odo, "setpoint": sp_rows, "command": cmd_rows,
                                               "actuators": act_rows, "status": status})


#: How old the DVL's altitude may be for the altitude mode [s] (two of its pings at 5 Hz; older: no lock)
ALTITUDE_FRESH_S = 0.45
_ESTIMATE_COLUMNS = ("t", "x", "y", "z", "psi", "u", "v", "w", "sigma_x", "sigma_y", "sigma_z", "sigma_psi", "nees",
                     "gyro_bias_z", "ahrs_heading_bias", "true_x", "true_y", "true_z", "true_psi",
                     "true_gyro_bias_z", "gnss_fixes_fused", "dvl_scale_factor", "dvl_misalignment_roll",
                     "dvl_misalignment_pitch", "dvl_misalignment_yaw", "sigma_dvl_scale_factor",
                     "sigma_dvl_misalignment_roll", "sigma_dvl_misalignment_pitch", "sigma_dvl_misalignment_yaw",
                     "sigma_ahrs_heading_bias", "true_ahrs_heading_bias", "depth_offset", "density_scale",
                     "sigma_depth_offset", "sigma_density_scale", "current_north", "current_east",
                     "sigma_current_north", "sigma_current_east", "true_current_north", "true_current_east",
                     "wave_head", "pressure_depth", "altitude", "true_altitude", "controller_z", "controller_theta")


def _run_estimated(sim: Simulator, autopilot, guidance: Guidance, duration_s: float, nav: NavigationSetup) -> dict:
    """The loop flown on the estimate.

    The sensors are sampled at every simulator step and the filter fed; the autopilot and the
    guidance are given the estimate (and the speed log's water speed, as before).
    """
    steps, every = _steps_and_period(sim, autopilot, duration_s)
    sensors = nav.sensors or load_sensor_parameters()
    suite = SensorSuite(sensors, sim.dt, nav.seed, nav.faults, nav.water_depth_m, sim.params.gravity, nav.waves,
                        nav.seabed)
    hold = None
    if nav.altitude is not None:  # the altitude mode: the depth setpoint from the DVL's altitude
        from infante_control.guidance.altitude import AltitudeHold

        hold = AltitudeHold(nav.altitude, sim.params.depth_rating)
    altitude, altitude_time = math.nan, -math.inf  # the DVL's last altitude reading and its time
    s = sim.state
    cb = sim.current_body()
    first = suite.sample(0, sim.time, s, cb)
    start_error = initial_position_error(nav.seed, nav.initial_position_sigma_m)  # the ROS stack's draw too
    v0 = first.dvl if first.dvl is not None else (np.array(s[6:9]) + cb + np.random.default_rng(nav.seed + 101)
                                                  .normal(0.0, nav.initial_velocity_sigma_mps, 3))
    noise = FilterNoise.from_sensor_parameters(nav.filter_sensors or sensors)
    if nav.waves is not None and nav.wave_filter:  # told the sea the operator expects: its peak, where it goes
        noise = dataclasses.replace(noise, wave_frequency_rad_s=nav.waves.peak_frequency(),
                                    wave_direction_rad=nav.wave_direction_rad,
                                    wave_pressure_sigma_m=nav.waves.pressure_head_sigma(float(s[2])))
    separator = None
    if nav.waves is not None and nav.wave_filter:  # the controllers' wave filter, told the same sea
        from infante_nav.wave_separation import SeparationSettings, WaveSeparator, wave_motion_sigmas

        heave, slope = wave_motion_sigmas(nav.waves, float(s[2]))
        separator = WaveSeparator(SeparationSettings(nav.waves.peak_frequency(), nav.wave_direction_rad,
                                                     max(heave, 1e-3), max(slope, 1e-4), gravity=noise.gravity,
                                                     **(nav.wave_separation or {})))
    start = np.array(s[0:3]) + start_error
    if first.pressure_pa is not None:  # the depth from the first pressure reading, as the node starts
        start[2] = noise.depth_from_pressure(first.pressure_pa)
    navigator = Navigator(noise, (sensors.gnss.datum_latitude, sensors.gnss.datum_longitude), start,
                          v0, float(first.imu.euler[2]), sim.time, nav.initial_position_sigma_m,
                          nav.initial_velocity_sigma_mps, nav.gates)
    navigator.feed(first)
    odo, est, sp_rows, cmd_rows, act_rows, status, true_cross = [], [], [], [], [], [], []
    pressure_depth = math.nan  # the last pressure reading's depth, as the sensor alone gives it [m]
    for k in range(steps + 1):
        s = sim.state
        if k > 0:
            readings = suite.sample(k, sim.time, s, sim.current_body())
            navigator.feed(readings)
            if readings.pressure_pa is not None:
                pressure_depth = noise.depth_from_pressure(readings.pressure_pa)
            if readings.altitude_m is not None:
                altitude, altitude_time = readings.altitude_m, sim.time
        m = sim.measure_flat()
        t = m[0]
        cb = sim.current_body()
        truth = (s[0], s[1], s[2], s[6] + cb[0], s[7] + cb[1], s[8] + cb[2], wrap_angle(s[5]))
        odo.append((t, s[0], s[1], s[2], s[3], s[4], s[5], truth[3], truth[4], truth[5], s[9], s[10], s[11]))
        act_rows.append((t, s[12], s[13], s[14], s[15]))
        if k % every == 0:  # the estimate against the truth at the autopilot's instants
            f = navigator.filter
            sig = f.sigmas
            est.append((t, f.x[0], f.x[1], f.x[2], f.x[6], f.x[3], f.x[4], f.x[5], sig[0], sig[1], sig[2], sig[6],
                        f.nees(np.array(truth)), f.x[10], f.x[11], s[0], s[1], s[2], wrap_angle(s[5]),
                        suite.imu.gyro_bias[2], f.counts["gnss"].fused, *f.x[12:16], *sig[12:16], sig[11],
                        suite.imu.heading_bias, f.x[16], f.x[17], sig[16], sig[17], f.x[18], f.x[19], sig[18],
                        sig[19], sim.current_ned[0], sim.current_ned[1], f.x[20], pressure_depth,
                        altitude if t - altitude_time <= ALTITUDE_FRESH_S else math.nan,
                        (nav.seabed.depth_at(s[0], s[1]) - s[2]) if nav.seabed is not None else math.nan))
            meas = navigator.odometry(water_speed_mps=m[14])
            if separator is not None:  # the fins answer the low-frequency motion, not the first-order waves
                meas = separator.update(meas)
            est[-1] += (meas.z, meas.theta)  # what the controllers were given
            setpoint = guidance.update(t, meas.x, meas.y, math.atan2(meas.v, meas.u), meas.u, measurement=meas)
            if hold is not None:  # over the seabed: its depth less the altitude asked for (no lock: None)
                fresh = altitude if t - altitude_time <= ALTITUDE_FRESH_S else None
                setpoint = dataclasses.replace(setpoint, depth_m=hold.update(t, meas.z, fresh))
            true_cross.append(true_cross_track(guidance.path, setpoint.path_leg, s[0], s[1]))
            _command_and_record(sim, autopilot, meas, setpoint, t, s, sp_rows, cmd_rows, status)
        if k < steps:
            sim.step()
    rows = {"odometry": odo, "setpoint": sp_rows, "command": cmd_rows, "actuators": act_rows, "status": status}
    out = _series_and_metrics(sim, guidance, rows, true_cross_track_m=np.array(true_cross, dtype=float))
    table = np.array(est, dtype=float)
    out["estimate"] = {c: np.ascontiguousarray(table[:, i]) for i, c in enumerate(_ESTIMATE_COLUMNS)}
    e = out["estimate"]
    nav_metrics = navigation_metrics({"x": e["true_x"], "y": e["true_y"], "z": e["true_z"], "psi": e["true_psi"]}, e)
    for sensor, counts in navigator.filter.counts.items():
        nav_metrics[f"{sensor}_fused"] = counts.fused
        nav_metrics[f"{sensor}_rejected"] = counts.rejected
        nav_metrics[f"{sensor}_reacquired"] = counts.reacquired
    nav_metrics["readings_refused"] = int(sum(navigator.refused.values()))
    d = sensors.dvl  # the unit's own errors, beside the filter's estimates of them (its sound speed as a scale)
    nav_metrics["true_dvl_scale_factor"] = d.scale_gain - 1.0
    for axis in ("roll", "pitch", "yaw"):
        nav_metrics[f"true_dvl_misalignment_{axis}"] = getattr(d, f"misalignment_{axis}")
    nav_metrics["true_ahrs_heading_bias"] = float(suite.imu.heading_bias)
    pr, rho_g = sensors.pressure, noise.water_density * noise.gravity  # the depth's errors as the states hold them
    nav_metrics["true_depth_offset"] = (pr.bias_pa + pr.atmosphere + pr.atmosphere_error - noise.atmosphere_pa) / rho_g
    nav_metrics["true_density_scale"] = (pr.water_density + pr.density_error) / noise.water_density - 1.0
    out["navigation"] = nav_metrics
    return out


def true_cross_track(path, leg: float, north: float, east: float) -> float:
    """The signed cross-track error [m] of the true position (north, east) against ``path``'s segment ``leg``.

    What the guidance computes from its navigation, computed from the truth instead: on the estimate
    the two differ by the navigation's error. NaN without a path.
    """
    if path is None:
        return math.nan
    if hasattr(path, "leg_geometry"):
        return path.leg_geometry(int(leg), north, east)[1]
    return path.geometry(north, east)[1]


def _series_and_metrics(sim: Simulator, guidance: Guidance, rows: dict,
                        true_cross_track_m: np.ndarray | None = None) -> dict:
    """The series as arrays and the run's metrics.

    With ``true_cross_track_m`` (a run flown on the estimate) the path metrics are the true
    cross-track's; the guidance's own is kept as ``setpoint['cross_track_error_m']`` and the true
    one added as ``setpoint['true_cross_track_m']``.
    """
    out = {}
    for key, names in _COLUMNS.items():
        table = np.array(rows[key], dtype=float).reshape(-1, len(names))
        out[key] = {c: np.ascontiguousarray(table[:, i]) for i, c in enumerate(names)}
    status = rows["status"]
    path = guidance.path
    judged = out["setpoint"]
    if true_cross_track_m is not None:
        out["setpoint"]["true_cross_track_m"] = true_cross_track_m
        judged = dict(out["setpoint"], cross_track_error_m=true_cross_track_m)
    out["metrics"] = run_metrics(out["odometry"], judged, out["actuators"], out["command"],
                                 sim.params.fin_limit,
                                 path_length_m=first_lap_length([p[:2] for p in guidance.path_points()])
                                 if path is not None else None)
    out["metrics"]["max_slack"] = float(np.max(out["status"]["max_slack"])) if status else 0.0
    out["metrics"]["fallback_steps"] = int(np.sum(out["status"]["fallback"])) if status else 0
    return out
