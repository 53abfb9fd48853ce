"""The DVL's calibration (issue 45): the unit's errors drawn from their spreads, what the filter is
told, its calibration states learning them on a calibration leg, the lever arm compensated, and the
straight-leg drift the figures are measured with.

The filter's arithmetic is held to other methods in test_ekf_arithmetic (the observation against the
simulator's DVL and scipy's rotations, its Jacobian against finite differences); here the filter is
held to the truth.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from infante_nav.consistency import averaged_nees_band, cep, straight_leg_drift

from infante_missions.campaign import navigation_setup, run_scenario_core
from infante_missions.scenario import ScenarioError, load_scenario, scenario_from_document, stack_parameters
from infante_sim.sensor_dispersion import (
    dispersed_sensors,
    error_spreads_from_document,
    filter_sensors,
    load_error_spreads,
)
from infante_sim.sensors import SensorConfigError, load_sensor_parameters

SENSORS = load_sensor_parameters()
SPREADS = load_error_spreads()


# ---------------------------------------------------------------- the unit and what the filter is told
def test_units_drawn_from_the_spreads_have_the_spreads_and_repeat_with_their_seed():
    draws = [dispersed_sensors(SENSORS, SPREADS, seed).dvl for seed in range(1500)]
    scale = np.array([d.scale_factor for d in draws])
    angles = np.array([[d.misalignment_roll, d.misalignment_pitch, d.misalignment_yaw] for d in draws])
    sound = np.array([d.sound_speed_error for d in draws])
    lever = np.array([[d.lever_arm_x, d.lever_arm_y, d.lever_arm_z] for d in draws])
    assert np.std(scale) == pytest.approx(SPREADS.scale_factor, rel=0.08)
    np.testing.assert_allclose(np.std(angles, axis=0), SPREADS.misalignment, rtol=0.08)
    assert np.std(sound) == pytest.approx(SPREADS.sound_speed_error, rel=0.08)
    np.testing.assert_allclose(np.mean(lever, axis=0), SPREADS.lever_arm, atol=0.002)
    np.testing.assert_allclose(np.std(lever, axis=0), SPREADS.lever_arm_survey, rtol=0.08)
    assert abs(np.corrcoef(angles.T)[0, 2]) < 0.1  # the axes drawn apart
    assert dispersed_sensors(SENSORS, SPREADS, 7) == dispersed_sensors(SENSORS, SPREADS, 7)
    assert dispersed_sensors(SENSORS, SPREADS, 7) != dispersed_sensors(SENSORS, SPREADS, 8)


def test_the_filter_is_told_the_datasheet_the_drawing_and_the_spreads_never_the_units_errors():
    unit = dispersed_sensors(SENSORS, SPREADS, 3)
    told = filter_sensors(unit, SPREADS, calibration_states=True, dispersed=True).dvl
    assert (told.scale_factor, told.misalignment_roll, told.misalignment_pitch, told.misalignment_yaw,
            told.sound_speed_error) == (0.0,) * 5
    assert (told.lever_arm_x, told.lever_arm_y, told.lever_arm_z) == SPREADS.lever_arm  # not the unit's as built
    assert told.calibration_misalignment_sigma == SPREADS.misalignment
    # the sound speed is one more scale factor to the filter: its prior is both
    assert told.calibration_scale_sigma == pytest.approx(math.hypot(SPREADS.scale_factor, 3.0 / 1500.0))
    # the IMU: the earth's rate told (the latitude is known), its scale factors and instability not
    unit_imu = unit.imu
    assert unit_imu.earth_rate == SPREADS.earth_rate > 0
    assert unit_imu.gyro_scale_factor_sigma == SPREADS.gyro_scale_factor
    told_imu = filter_sensors(unit, SPREADS, calibration_states=True, dispersed=True).imu
    assert told_imu.earth_rate == SPREADS.earth_rate
    assert told_imu.gyro_scale_factor_sigma == told_imu.gyro_bias_instability == 0.0
    plain = filter_sensors(SENSORS, None, calibration_states=False, dispersed=False).dvl
    assert plain.calibration_scale_sigma == plain.calibration_misalignment_sigma == 0.0
    with pytest.raises(SensorConfigError, match="spreads"):
        filter_sensors(SENSORS, None, calibration_states=True, dispersed=False)


@pytest.mark.parametrize("entry, value, message", [
    ("misalignment", 0.5, r"spreads\.dvl\.misalignment = 0\.5 rad is outside \[0, 0\.1\]"),
    ("scale_factor", float("nan"), r"spreads\.dvl\.scale_factor = nan is not a finite number"),
    ("lever_arm_x", -9.0, r"spreads\.dvl\.lever_arm_x = -9\.0 m is outside \[-5, 5\]"),
])
def test_a_spreads_file_that_cannot_be_used_names_the_entry_and_the_value(entry, value, message):
    import yaml

    from infante_sim.params import config_file

    document = yaml.safe_load(config_file("sensor_spreads.yaml").read_text())
    document["spreads"]["dvl"][entry]["value"] = value
    with pytest.raises(SensorConfigError, match=message):
        error_spreads_from_document(document, "spreads.yaml")


def test_a_filter_prior_beyond_a_small_angle_calibration_is_refused():
    from infante_core.errors import InputError
    from infante_nav.ekf import FilterNoise

    with pytest.raises(InputError, match="calibration prior"):
        FilterNoise.from_sensor_parameters(dataclasses.replace(SENSORS, dvl=dataclasses.replace(
            SENSORS.dvl, calibration_misalignment_sigma=0.5)))


# ---------------------------------------------------------------- the scenario's keys
def _calibration_document(**sensors):
    import yaml

    from infante_missions.scenario import config_dir

    document = yaml.safe_load((config_dir("scenarios") / "nav_calibration.yaml").read_text())
    document["sensors"].update(sensors)
    return document


@pytest.mark.parametrize("sensors, message", [
    ({"dvl_errors": {"misalignment_heave": 0.01}}, r"sensors\.dvl_errors\.misalignment_heave"),
    ({"dvl_errors": {"misalignment_yaw": 0.5}}, r"sensors\.dvl_errors\.misalignment_yaw.*0\.5"),
    ({"dvl_errors": [0.01]}, r"sensors\.dvl_errors must be a mapping"),
    ({"calibration_states": "yes"}, r"sensors\.calibration_states must be true or false, got 'yes'"),
    ({"gnss_horizontal_noise_m": 0.0}, r"sensors\.gnss_horizontal_noise_m"),
])
def test_a_scenarios_unit_errors_are_checked_by_name(sensors, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_from_document(_calibration_document(**sensors), "cal.yaml")


def test_the_ros_stack_refuses_what_it_would_not_fly_rather_than_ignore_it():
    scenario = load_scenario("nav_calibration")
    with pytest.raises(ScenarioError, match=r"sensors\.dispersed_errors, sensors\.calibration_states, "
                                            r"sensors\.gnss_horizontal_noise_m are flown on the pure core only"):
        stack_parameters(scenario, "gs", None)


def test_a_scenarios_setup_gives_the_unit_its_errors_and_the_filter_the_datasheet():
    scenario = dataclasses.replace(load_scenario("nav_calibration"), seed=5)
    setup = navigation_setup(scenario)
    assert setup.sensors.dvl == dispersed_sensors(setup.sensors, SPREADS, 5).dvl
    assert setup.sensors.gnss.horizontal_noise == setup.filter_sensors.gnss.horizontal_noise == 0.5
    assert setup.filter_sensors.dvl.misalignment_yaw == 0.0 and setup.filter_sensors.dvl.calibration_scale_sigma > 0
    injected = scenario_from_document(_calibration_document(dispersed_errors=False,
                                                            dvl_errors={"misalignment_yaw": 0.01}), "x")
    setup = navigation_setup(injected)
    assert setup.sensors.dvl.misalignment_yaw == 0.01 and setup.sensors.dvl.lever_arm_x == 0.0
    assert setup.filter_sensors.dvl.misalignment_yaw == 0.0 and setup.filter_sensors.dvl.lever_arm_x == 0.0


# ---------------------------------------------------------------- the filter learns the unit
def _surface_leg(calibration: bool, duration_s: float = 300.0):
    """The calibration leg alone, shortened: 0.3 % scale, 0.5 deg on each axis; the filter with its states or not."""
    scenario = scenario_from_document(_calibration_document(
        dispersed_errors=False, calibration_states=calibration,
        dvl_errors={"scale_factor": 0.003, "misalignment_roll": math.radians(0.5),
                    "misalignment_pitch": math.radians(0.5), "misalignment_yaw": math.radians(0.5)}), "cal.yaml")
    scenario = dataclasses.replace(scenario, duration_s=duration_s)
    return run_scenario_core(scenario, "gs")


def test_on_the_calibration_leg_the_filter_learns_the_scale_the_pitch_and_the_yaw_to_its_heading_reference():
    out = _surface_leg(calibration=True)
    e, nav = out["estimate"], out["navigation"]
    start_sigma = e["sigma_dvl_scale_factor"][0]
    assert abs(e["dvl_scale_factor"][-1] - nav["true_dvl_scale_factor"]) < 3e-4  # within 0.03 % in 5 min
    assert e["sigma_dvl_scale_factor"][-1] < 0.1 * start_sigma
    assert abs(math.degrees(e["dvl_misalignment_pitch"][-1] - nav["true_dvl_misalignment_pitch"])) < 0.05
    # what a position fix sees of the yaw: the DVL's yaw less the AHRS heading's bias
    seen = e["dvl_misalignment_yaw"][-1] - e["ahrs_heading_bias"][-1]
    truth = nav["true_dvl_misalignment_yaw"] - nav["true_ahrs_heading_bias"]
    assert abs(math.degrees(seen - truth)) < 0.1
    for axis in ("roll", "pitch", "yaw"):  # every error inside 3 of the filter's sigma at the end
        error = e[f"dvl_misalignment_{axis}"][-1] - nav[f"true_dvl_misalignment_{axis}"]
        assert abs(error) < 3 * e[f"sigma_dvl_misalignment_{axis}"][-1], axis
    assert nav["gnss_fused"] > 250  # the leg was flown with its fixes
    assert nav["outside_3sigma_fraction"] < 0.05


def test_without_the_calibration_states_the_same_unit_makes_the_filter_overconfident():
    out = _surface_leg(calibration=False, duration_s=200.0)
    nav = out["navigation"]
    assert np.count_nonzero(out["estimate"]["dvl_scale_factor"]) == 0
    assert nav["nees_mean"] > 50  # the failure the states prevent: errors far outside the filter's sigma


def test_a_lever_arm_the_filter_is_told_is_compensated_in_the_turns():
    """A transducer 1.5 m ahead of the origin reads r x 1.5 m of sway in a turn. Told of it the filter
    keeps its velocity; not told, its sway error is that term and its DVL innovations are outside their noise."""
    from infante_missions.closed_loop import NavigationSetup

    scenario = dataclasses.replace(load_scenario("nav_circle_depth"), duration_s=120.0)
    mounted = dataclasses.replace(SENSORS, dvl=dataclasses.replace(SENSORS.dvl, lever_arm_x=1.5))
    told = run_scenario_core_with(scenario, NavigationSetup(sensors=mounted, water_depth_m=60.0))
    untold = run_scenario_core_with(scenario, NavigationSetup(sensors=mounted, filter_sensors=SENSORS,
                                                              water_depth_m=60.0))
    r = np.abs(told["odometry"]["r"][told["odometry"]["t"] > 60.0]).mean()
    assert r > 0.015  # the circle turns (100 m at 2 m/s): the term is r x 1.5 m
    sway = {name: np.sqrt(np.mean((out["estimate"]["v"] - _true_sway(out)) ** 2)) for name, out in
            (("told", told), ("untold", untold))}
    assert sway["untold"] > 0.5 * r * 1.5
    assert sway["told"] < 0.2 * sway["untold"]


def run_scenario_core_with(scenario, navigation):
    from infante_control.guidance.core import build_guidance
    from infante_missions.campaign import _nominal, make_autopilot
    from infante_missions.closed_loop import run
    from infante_sim.simulator import Simulator

    i = scenario.initial
    sim = Simulator(_nominal(), dt=0.01, initial_depth=i["depth_m"], initial_speed=i["speed_mps"],
                    initial_heading=i["heading_rad"], seed=scenario.seed)
    return run(sim, make_autopilot("gs", scenario), build_guidance(scenario.guidance), scenario.duration_s,
               navigation=navigation)


def _true_sway(out):
    """The true sway over ground at the estimate's instants (the odometry's at the same times)."""
    odo, est = out["odometry"], out["estimate"]
    return np.interp(est["t"], odo["t"], odo["v"])


# ---------------------------------------------------------------- the figures' arithmetic
def test_straight_leg_drift_is_the_error_the_leg_added_over_the_distance_flown_on_it():
    segments = [("line", 0.0, 0.0, 100.0, 0.0), ("arc", 100.0, 10.0, 10.0, 0.0, 1.0, True),
                ("line", 100.0, 20.0, 0.0, 20.0), ("line", 0.0, 20.0, 0.0, 200.0)]
    t = np.arange(0.0, 301.0)
    north = np.concatenate([np.linspace(0, 110, 111), np.full(40, 100.0), np.linspace(100, -10, 111),
                            np.zeros(39)])[:len(t)]
    east = np.concatenate([np.zeros(111), np.linspace(0, 20, 40), np.full(111, 20.0), np.full(39, 20.0)])[:len(t)]
    leg = np.concatenate([np.zeros(111), np.ones(40), np.full(111, 2), np.full(39, 3)])[:len(t)]
    # on leg 0 the estimate drifts 1 m to the right per 100 m (a 0.57 deg heading error): 1 %
    err_e = np.where(leg == 0, 0.01 * north, 1.0)
    err_n = np.where(leg == 2, 0.002 * (100.0 - north), 0.0)  # leg 2: 0.2 % of drift along it (behind)
    truth = {"x": north, "y": east}
    fixes = np.where(t >= 280, 1, 0)  # a fix during leg 3: not a dead-reckoned leg
    estimate = {"x": north + err_n, "y": east + err_e, "gnss_fixes_fused": fixes}
    legs = straight_leg_drift(segments, leg, truth, estimate, min_length_m=50.0)
    assert [row["leg"] for row in legs] == [0, 2]
    first, second = legs
    assert first["distance_m"] == pytest.approx(100.0)  # cut where the line ends, not where the leg index changed
    assert first["drift_pct"] == pytest.approx(1.0) and first["cross_pct"] == pytest.approx(1.0)
    assert first["along_pct"] == pytest.approx(0.0, abs=1e-12)
    assert second["drift_pct"] == pytest.approx(0.2) and second["along_pct"] == pytest.approx(-0.2)


def test_cep_and_the_averaged_nees_band():
    assert cep(np.arange(1, 101)) == (50.5, 95.05)
    low, high = averaged_nees_band(1)
    assert (round(low, 2), round(high, 2)) == (1.69, 16.01)  # one run: the single-sample band
    low40, high40 = averaged_nees_band(40)
    assert low < low40 < 7.0 < high40 < high


# ---------------------------------------------------------------- the pressure depth's errors
def _depth_run(told: bool):
    """nav_lawnmower's first 150 s with a 700 Pa offset and a 0.3 % denser sea; the filter told the spreads or not."""
    import yaml

    from infante_missions.scenario import config_dir

    document = yaml.safe_load((config_dir("scenarios") / "nav_lawnmower.yaml").read_text())
    document["duration_s"] = 150
    document["sensors"].update(pressure_errors={"bias_pa": 700.0, "density_error": 3.075}, calibration_states=told)
    return run_scenario_core(scenario_from_document(document, "depth.yaml"), "gs")


def test_the_depth_estimate_carries_the_pressure_depths_offset_and_density_when_told_of_them():
    out = _depth_run(told=True)
    e, nav = out["estimate"], out["navigation"]
    error = e["z"] - e["true_z"]
    expected = 700.0 / (1025.0 * 9.81) + 0.003 * 15.0  # the offset and the density at 15 m: 0.115 m
    assert nav["true_depth_offset"] == pytest.approx(700.0 / (1025.0 * 9.81))
    assert nav["true_density_scale"] == pytest.approx(0.003)
    assert np.median(np.abs(error)) == pytest.approx(expected, rel=0.25)  # nothing observes them at 15 m
    assert np.all(np.abs(error) < 3 * e["sigma_z"])
    assert e["sigma_z"][-1] > expected / 2  # the sigma is the budget's, not the noise's
    # and both terms of it: the offset's and the density's at 15 m (unobserved in level flight)
    budget = math.hypot(e["sigma_depth_offset"][-1], e["true_z"][-1] * e["sigma_density_scale"][-1])
    assert e["sigma_z"][-1] == pytest.approx(budget, rel=0.01)
    assert e["sigma_z"][-1] > 1.04 * e["sigma_depth_offset"][-1]
    untold = _depth_run(told=False)["estimate"]
    assert np.mean(np.abs(untold["z"] - untold["true_z"]) > 3 * untold["sigma_z"]) > 0.9


def test_without_their_prior_the_pressure_states_stay_zero_and_the_correction_is_the_plain_one():
    from infante_nav.ekf import FilterNoise, NavigationFilter

    noise = FilterNoise.from_sensor_parameters(SENSORS)
    f = NavigationFilter(noise, (0.0, 0.0, 10.0), (2.0, 0.0, 0.0), 0.0)
    P, x = f.P.copy(), f.x.copy()
    reading = noise.atmosphere_pa + noise.water_density * noise.gravity * 10.3
    f.correct_pressure(reading)
    variance = (noise.pressure_noise_pa / (noise.water_density * noise.gravity)) ** 2
    gain = P[:, 2] / (P[2, 2] + variance)
    np.testing.assert_allclose(f.x, x + gain * (10.3 - x[2]), rtol=0, atol=1e-12)
    assert f.x[16] == f.x[17] == 0.0 and np.count_nonzero(f.P[16:, :]) == 0


def test_a_dvl_reacquisition_widens_the_velocity_not_the_calibration_or_the_gyro_bias():
    """Readings 0.5 m/s off for longer than the gate's span are taken again with the velocity's variance
    widened; the DVL's row also touches the scale, the misalignment and the z-gyro bias (through the lever
    arm), and a dropout did not make those wrong: their variances are as they were."""
    from infante_nav.ekf import FilterNoise, NavigationFilter

    mounted = dataclasses.replace(SENSORS, dvl=dataclasses.replace(SENSORS.dvl, lever_arm_x=1.0, lever_arm_y=0.2))
    f = NavigationFilter(FilterNoise.from_sensor_parameters(mounted), (0.0, 0.0, 10.0), (2.0, 0.0, 0.0), 0.0)
    f.P[3, 3] = 1e-3 ** 2  # the filter sure of its surge to 1 mm/s: a reading 0.5 m/s off is rejected
    level = (np.array([0.0, 0.0, 0.01]), np.array([0.0, 0.0, -9.81]))
    reacquired = False
    for k in range(1, 1001):
        f.predict(0.01 * k, *level, 0.0, 0.0)
        if k % 20 == 0:
            before = np.diag(f.P).copy()
            f.correct_dvl(np.array([2.5, 0.0, 0.0]))
            if f.counts["dvl"].reacquired:
                reacquired = True
                break
    assert reacquired
    assert np.count_nonzero(f.P[12:16, :]) == 0  # no prior, and none given by the re-acquisition
    assert f.P[10, 10] <= before[10] * 1.001  # the gyro bias: not widened by (0.5 m/s)^2


# ---------------------------------------------------------------- water track
def _water_track_run():
    scenario = load_scenario("nav_water_track")
    sensors = dict(scenario.sensors, dvl_dropouts=[[60.0, 100.0]])
    return run_scenario_core(dataclasses.replace(scenario, duration_s=110.0, sensors=sensors), "gs")


def test_water_track_learns_the_current_and_carries_the_velocity_when_bottom_lock_is_lost():
    out = _water_track_run()
    e, nav = out["estimate"], out["navigation"]
    assert nav["dvl_water_fused"] > 500 and nav["dvl_water_rejected"] == 0
    loss = (e["t"] >= 60.0) & (e["t"] <= 100.0)
    current_error = np.hypot(e["current_north"] - e["true_current_north"], e["current_east"] - e["true_current_east"])
    assert current_error[loss].max() < 0.03  # learnt from bottom and water track together before the loss
    assert np.all(current_error[loss] < 3 * np.hypot(e["sigma_current_north"], e["sigma_current_east"])[loss])
    assert nav["dvl_water_fused"] == 5 * 110 + 1  # every ping's, the 40 s without bottom lock too
    assert nav["dvl_fused"] < 5 * 110 + 1 - 5 * 40 + 1
    sway = np.abs(e["v"] - _true_sway(out))[loss]
    assert sway.max() < 0.02
    outside = ((np.abs(e["x"] - e["true_x"]) > 3 * e["sigma_x"]) | (np.abs(e["y"] - e["true_y"]) > 3 * e["sigma_y"]))
    assert not outside.any()


def test_a_water_track_reading_for_a_filter_told_of_none_is_refused_with_its_reason():
    from infante_nav.ekf import FilterNoise
    from infante_nav.navigator import Navigator

    nav = Navigator(FilterNoise.from_sensor_parameters(SENSORS), (38.7, -9.4), (0.0, 0.0, 10.0), (2.0, 0.0, 0.0), 0.0)
    nav.imu(0.0, np.zeros(3), np.array([0.0, 0.0, -9.81]), (0.0, 0.0, 0.0))
    assert nav.dvl_water(0.0, (2.0, 0.0, 0.0)) is False
    assert nav.refused["dvl_water"] == 1 and "told of no water track" in nav.last_refusal


# ---------------------------------------------------------------- every sensor's lever arm
def _mounted_run(name: str, duration_s: float, sensors, told: bool):
    from infante_missions.closed_loop import NavigationSetup

    scenario = dataclasses.replace(load_scenario(name), duration_s=duration_s)
    s = scenario.sensors
    setup = NavigationSetup(sensors=sensors, filter_sensors=None if told else SENSORS, water_depth_m=s["water_depth_m"],
                            initial_position_sigma_m=s["initial_position_sigma_m"])
    return run_scenario_core_with(scenario, setup)


def test_a_pressure_port_ahead_of_the_origin_reads_the_pitch_and_the_filter_told_of_it_takes_it_out():
    """A port 1.5 m ahead reads 1.5 sin(theta) shallower when the bow pitches up: through nav_circle_depth's
    10 -> 20 m step the untold filter's depth is off by that; the told one's is not."""
    mounted = dataclasses.replace(SENSORS, pressure=dataclasses.replace(SENSORS.pressure, lever_arm_x=1.5))
    errors = {}
    for told in (True, False):
        e = _mounted_run("nav_circle_depth", 110.0, mounted, told)["estimate"]
        step = (e["t"] > 60.0) & (e["t"] < 110.0)
        errors[told] = np.abs(e["z"] - e["true_z"])[step].max()
    assert errors[False] > 0.1  # the step pitches the bow by several degrees: tenths of a metre at the port
    assert errors[True] < 0.3 * errors[False]


def test_a_gnss_mast_aft_of_the_origin_is_compensated_with_the_heading():
    """The antenna 1.5 m aft: flying north on the surface, its fixes are 1.5 m south of the origin. Told,
    the filter puts the origin where it is; untold, 1.5 m behind it."""
    mounted = dataclasses.replace(SENSORS, gnss=dataclasses.replace(SENSORS.gnss, lever_arm_x=-1.5))
    errors = {}
    for told in (True, False):
        e = _mounted_run("nav_surfacing", 110.0, mounted, told)["estimate"]
        late = e["t"] > 90.0
        errors[told] = np.hypot(e["x"] - e["true_x"], e["y"] - e["true_y"])[late].mean()
    assert errors[False] > 1.0
    assert errors[True] < 0.5 * errors[False]


# ---------------------------------------------------------------- the IMU's errors
def test_gyros_that_read_the_earths_rate_are_compensated_by_a_filter_told_the_latitude():
    """At 38.7 deg the gyros read 4.6e-5 rad/s (9.4 deg/h) of the earth's rate about the vertical. Told, the
    filter takes it out and its z-gyro bias stays the gyro's; not told, the bias state takes the earth's
    rate for a bias (the heading itself is held by the AHRS's either way)."""
    from infante_sim.sensors import EARTH_RATE_RAD_S

    reading = dataclasses.replace(SENSORS, imu=dataclasses.replace(SENSORS.imu, earth_rate=EARTH_RATE_RAD_S))
    bias_error = {}
    for told in (True, False):
        e = _mounted_run("nav_lawnmower", 150.0, reading, told)["estimate"]
        late = e["t"] > 100.0
        bias_error[told] = np.abs(e["gyro_bias_z"] - e["true_gyro_bias_z"])[late].mean()
    vertical = EARTH_RATE_RAD_S * math.sin(math.radians(SENSORS.gnss.datum_latitude))
    assert bias_error[True] < 0.05 * vertical
    assert bias_error[False] > 0.5 * vertical  # the untold filter's bias is the earth's rate, not the gyro's


def test_the_imus_extra_errors_are_off_by_default_and_leave_the_noise_draws_as_they_were():
    """With scale factors and a bias instability on, the readings move; off (the file), they are what
    they were before the errors existed: the base generator's draws are untouched."""
    from infante_sim.sensors import ImuModel

    rate, accel, euler = np.array([0.01, -0.02, 0.05]), np.array([0.1, 0.0, 0.0]), np.array([0.01, 0.02, 0.3])
    plain = ImuModel(SENSORS.imu, SENSORS.ahrs, seed=4)
    reference = np.random.default_rng(4)  # the draws ImuModel makes, in its order
    np.testing.assert_array_equal(plain.gyro_bias, reference.normal(0.0, SENSORS.imu.gyro_bias_initial, 3))
    np.testing.assert_array_equal(plain.accel_bias, reference.normal(0.0, SENSORS.imu.accel_bias_initial, 3))
    reading = plain.measure(rate, accel, euler)
    scaled = ImuModel(dataclasses.replace(SENSORS.imu, gyro_scale_factor_sigma=1e-3, accel_scale_factor_sigma=1e-3,
                                          gyro_bias_instability=1e-6, gyro_bias_correlation_s=100.0),
                      SENSORS.ahrs, seed=4)
    other = scaled.measure(rate, accel, euler)
    assert not np.allclose(other.angular_rate, reading.angular_rate, rtol=0, atol=1e-9)
    np.testing.assert_allclose(other.angular_rate, (rate * (1 + scaled.gyro_scale)) + scaled.gyro_bias_gm
                               + (reading.angular_rate - rate), rtol=0, atol=1e-12)
    with pytest.raises(SensorConfigError, match="gyro_bias_correlation_s"):
        ImuModel(dataclasses.replace(SENSORS.imu, gyro_bias_instability=1e-6), SENSORS.ahrs)
