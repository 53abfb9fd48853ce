"""Navigation (issue 25): the EKF flown in the loop, on the scenarios' faults, against the goals.

Each scenario runs once per module (the pure core, no ROS); every test reads its figures.
The goals: lawnmower drift <= 0.5 % of distance travelled, depth / heading error RMS <= 0.05 m
/ 0.5 deg, NEES inside its 95 % band for >= 90 % of samples, the true cross-track on the
estimate <= 2x the truth-fed one plus the navigation's own error; a 60 s DVL dropout inside
3 sigma with the depth held to 0.2 m; 10 outliers at +5 m all rejected; a GNSS fix bringing the
error inside the fix's 95 % radius within 5 s.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from infante_missions.campaign import navigation_setup, run_scenario_core
from infante_missions.scenario import ScenarioError, load_scenario, scenario_from_document

_RUNS: dict = {}


def _run(name: str, controller: str = "mpc", **setup_changes) -> dict:
    """One scenario on the pure core, once per module and arguments."""
    key = (name, controller, repr(sorted(setup_changes.items())))
    if key not in _RUNS:
        scenario = load_scenario(name)
        if setup_changes:
            from infante_control.guidance.core import build_guidance
            from infante_missions.campaign import _nominal, make_autopilot
            from infante_missions.closed_loop import run
            from infante_sim.simulator import Simulator

            p, i = _nominal(), scenario.initial
            sim = Simulator(p, dt=0.01, initial_depth=i["depth_m"], initial_speed=i["speed_mps"],
                            initial_heading=i["heading_rad"], seed=scenario.seed)
            setup = dataclasses.replace(navigation_setup(scenario), **setup_changes)
            guidance = build_guidance(scenario.guidance, p.depth_rating)
            _RUNS[key] = run(sim, make_autopilot(controller, scenario), guidance, scenario.duration_s, navigation=setup)
        else:
            _RUNS[key] = run_scenario_core(scenario, controller)
    return _RUNS[key]


def _line_samples(out: dict, scenario_name: str) -> np.ndarray:
    """The setpoint samples flown on a straight leg (not an arc), after the first 20 s of each."""
    from infante_control.guidance.core import build_guidance

    path = build_guidance(load_scenario(scenario_name).guidance).path
    sp = out["setpoint"]
    leg = sp["path_leg"].astype(int)
    on_line = np.array([path.segments[k][0] == "line" for k in leg])
    changed = np.concatenate([[0.0], np.diff(leg) != 0]).astype(bool)
    start_of_leg = np.maximum.accumulate(np.where(changed, sp["t"], sp["t"][0]))
    return on_line & (sp["t"] - start_of_leg >= 20.0)


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_the_lawnmower_on_the_estimate_meets_the_navigation_goals(controller):
    nav = _run("nav_lawnmower", controller)["navigation"]
    assert nav["distance_travelled_m"] > 1200.0
    assert nav["drift_final_pct"] <= 0.5 and nav["drift_max_pct"] <= 0.5
    assert nav["depth_error_rms_m"] <= 0.05 and nav["heading_error_rms_deg"] <= 0.5
    assert nav["nees_in_band_fraction"] >= 0.90
    assert nav["readings_refused"] == 0 and nav["dvl_rejected"] + nav["pressure_rejected"] == 0


@pytest.mark.slow
def test_the_true_cross_track_on_the_estimate_is_the_truth_fed_one_plus_the_navigation_error():
    """Straight legs: RMS of the true cross-track <= 2 x the truth-fed run's + the RMS of the
    navigation's cross-track error (true minus what the guidance saw)."""
    estimated = _run("nav_lawnmower")
    truth_fed = run_scenario_core(load_scenario("lawnmower"), "mpc")
    sp = estimated["setpoint"]
    lines = _line_samples(estimated, "nav_lawnmower")
    true_rms = math.sqrt(np.mean(sp["true_cross_track_m"][lines] ** 2))
    nav_error_rms = math.sqrt(np.mean((sp["true_cross_track_m"] - sp["cross_track_error_m"])[lines] ** 2))
    truth_lines = _line_samples(truth_fed, "lawnmower")
    truth_rms = math.sqrt(np.mean(truth_fed["setpoint"]["cross_track_error_m"][truth_lines] ** 2))
    assert true_rms <= 2.0 * truth_rms + nav_error_rms
    assert true_rms >= 0.5 * nav_error_rms > 0.1  # it flew on the estimate: the truth is off by the navigation
    # and the metrics judge the true one, not the one the guidance saw
    assert estimated["metrics"]["cross_track_rms_m"] == pytest.approx(math.sqrt(np.mean(sp["true_cross_track_m"] ** 2)))


def test_a_60_s_dvl_dropout_stays_inside_its_3_sigma_and_holds_the_depth():
    out = _run("nav_dvl_dropout")
    nav, est = out["navigation"], out["estimate"]
    assert nav["dvl_fused"] == 180 * 5 + 1 - 60 * 5  # no reading in the dropout
    window = (est["t"] >= 60.0) & (est["t"] <= 125.0)
    for axis in ("x", "y", "z"):
        error = np.abs(est[axis] - est[f"true_{axis}"])[window]
        assert np.all(error <= 3.0 * est[f"sigma_{axis}"][window]), axis
    grew = np.hypot(est["sigma_x"], est["sigma_y"])[window]
    grew = grew.max() > 2.0 * grew[0]
    assert grew, "the position's uncertainty must grow while the DVL is out"
    assert np.max(np.abs(out["odometry"]["z"] - 15.0)) <= 0.2


def test_ten_pressure_outliers_at_5_m_are_all_rejected_and_the_depth_is_undisturbed():
    out = _run("nav_pressure_outliers")
    nav, est = out["navigation"], out["estimate"]
    assert nav["pressure_rejected"] == 10 and nav["pressure_reacquired"] == 0
    burst = (est["t"] >= 59.0) & (est["t"] <= 65.0)
    assert np.max(np.abs(est["z"] - est["true_z"])[burst]) < 0.05
    assert np.max(np.abs(out["odometry"]["z"] - 15.0)) < 0.05


def test_without_its_gate_the_filter_takes_the_outliers():
    """Break-it check of the gate: with a threshold no reading reaches, the burst moves the depth estimate."""
    from infante_nav.ekf import GateSettings

    out = _run("nav_pressure_outliers", gates={"pressure": GateSettings(1e9, 50)})
    est = out["estimate"]
    burst = (est["t"] >= 59.0) & (est["t"] <= 65.0)
    assert out["navigation"]["pressure_rejected"] == 0
    assert np.max(np.abs(est["z"] - est["true_z"])[burst]) > 0.3


def test_a_gyro_bias_step_is_learnt_and_the_heading_holds():
    out = _run("nav_gyro_bias_step", "gs")
    nav, est = out["navigation"], out["estimate"]
    assert est["true_gyro_bias_z"][-1] - est["true_gyro_bias_z"][0] == pytest.approx(1.75e-4, rel=1e-3)
    assert est["gyro_bias_z"][-1] == pytest.approx(est["true_gyro_bias_z"][-1], abs=2e-5)
    assert est["gyro_bias_z"][0] == pytest.approx(0.0, abs=1e-5)
    assert nav["heading_error_rms_deg"] <= 0.5 and nav["heading_rejected"] == 0


def test_a_surfacing_resets_the_drift_to_the_fixs_accuracy_within_5_s():
    out = _run("nav_surfacing")
    nav = out["navigation"]
    assert nav["horizontal_error_max_m"] > 10.0  # the start was known to 20 m: there was drift to reset
    assert nav["gnss_fused"] > 50 and nav["gnss_rejected"] == 0
    assert 30.0 < nav["gnss_first_fix_s"] < 100.0  # no fix at 10 m, a fix once at 0.2 m
    assert nav["horizontal_error_after_fix_m"] <= math.sqrt(5.991) * 2.5  # the fix's 95 % radius


def test_a_filter_tuned_to_a_dvl_ten_times_too_good_is_caught_by_its_nees():
    """The NEES test can fail: tell the filter the DVL is 10x better than it is and it is overconfident."""
    from infante_sim.sensors import load_sensor_parameters

    real = load_sensor_parameters()
    optimistic = dataclasses.replace(real, dvl=dataclasses.replace(real.dvl, scale_noise=real.dvl.scale_noise / 10,
                                                                   offset_noise=real.dvl.offset_noise / 10))
    honest = _run("nav_pressure_outliers")["navigation"]["nees_in_band_fraction"]
    fooled = _run("nav_pressure_outliers", filter_sensors=optimistic)["navigation"]["nees_in_band_fraction"]
    assert honest >= 0.9 > fooled


def test_the_seed_scenarios_stay_on_the_truth_and_the_new_ones_fly_on_the_estimate():
    for name in ("seed_gs_dive_200m", "seed_mpc_pulse", "seed_turning_circle", "circle_depth", "lawnmower"):
        assert load_scenario(name).navigation == "truth", name
        assert navigation_setup(load_scenario(name)) is None
    for name in ("nav_lawnmower", "nav_circle_depth", "nav_dvl_dropout", "nav_pressure_outliers",
                 "nav_gyro_bias_step", "nav_surfacing"):
        assert load_scenario(name).navigation == "estimated", name


@pytest.mark.parametrize("change, needle", [
    ({"navigation": "gps"}, "navigation must be one of ('truth', 'estimated'), got 'gps'"),
    ({"sensors": {"water_depth_m": -5}}, "sensors.water_depth_m"),
    ({"sensors": {"dvl_dropouts": [[100, 50]]}}, "dropout [100.0, 50.0] must end after it starts"),
    ({"sensors": {"dvl_dropouts": [[10, float("nan")]]}}, "sensors.dvl_dropouts: each entry must be 2 finite numbers"),
    ({"sensors": {"pressure_outliers": [[10, 2.5, 5.0]]}}, "readings 2.5 must be a whole number"),
    ({"sensors": {"gyro_bias_steps": [[10, 0, 0, 5.0]]}}, "beyond 0.1 rad/s"),
    ({"sensors": {"sonar": 1}}, "unknown field(s) ['sensors.sonar']"),
])
def test_a_bad_navigation_field_is_named_with_its_value(change, needle):
    doc = {"name": "x", "duration_s": 100, **change}
    with pytest.raises(ScenarioError) as caught:
        scenario_from_document(doc)
    assert needle in str(caught.value)


def _navigator():
    from infante_nav.ekf import FilterNoise
    from infante_nav.navigator import Navigator

    from infante_sim.sensors import load_sensor_parameters

    return Navigator(FilterNoise.from_sensor_parameters(load_sensor_parameters()), (38.7, -9.4), (0, 0, 10),
                     (2, 0, 0), 0.0)


@pytest.mark.parametrize("feed, sensor", [
    (lambda n: n.imu(0.01, [math.nan, 0, 0], [0, 0, -9.81], [0, 0, 0]), "imu"),
    (lambda n: n.imu(-5.0, [0, 0, 0], [0, 0, -9.81], [0, 0, 0]), "imu"),
    (lambda n: n.imu(0.01, [0, 0, 0], [0, 0, -9.81], [0, 1.5, 0]), "imu"),
    (lambda n: n.dvl(0.0, [math.inf, 0, 0]), "dvl"),
    (lambda n: n.dvl(0.0, [999999.9, 0, 0]), "dvl"),  # finite but impossible
    (lambda n: n.imu(0.01, [0, 0, 50.0], [0, 0, -9.81], [0, 0, 0]), "imu"),
    (lambda n: n.imu(0.01, [0, 0, 0], [0, 0, -999.0], [0, 0, 0]), "imu"),
    (lambda n: n.dvl(1e9, [2, 0, 0]), "dvl"),
    (lambda n: n.pressure(0.0, -3.0), "pressure"),
    (lambda n: n.pressure(0.0, math.nan), "pressure"),
    (lambda n: n.gnss(0.0, 95.0, 0.0), "gnss"),
    (lambda n: n.gnss(0.0, math.nan, 0.0), "gnss"),
])
def test_a_bad_reading_is_refused_counted_and_leaves_the_estimate_finite(feed, sensor):
    nav = _navigator()
    before = nav.filter.x.copy()
    assert feed(nav) is False
    assert nav.refused[sensor] == 1 and sensor in nav.last_refusal
    assert np.isfinite(nav.filter.x).all() and np.array_equal(nav.filter.x, before)
    assert np.isfinite(nav.filter.P).all()
