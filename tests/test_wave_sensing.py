"""The waves as the pressure sensor reads them, and the estimator's wave states (issue 44, in part).

Here the plant is held flat (``waves.loads: false``; their loads are tests/test_wave_loads.py's): the
sensor's reading is held to the wave field's own dynamic pressure, the field's pressure-head sigma to a
long record, and the filter's wave states to what they are for: a depth estimate that does not follow
the waves, consistent with its sigma.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from infante_missions.campaign import run_scenario_core
from infante_missions.scenario import ScenarioError, load_scenario, scenario_from_document, stack_parameters
from infante_sim.sensors import SensorSuite, load_sensor_parameters
from infante_sim.waves import WaveField, sea_state

SEA = WaveField.realise(sea_state("ss4", seed=3))


def test_the_pressure_is_the_kinematics_pressure_and_its_sigma_that_of_a_long_record():
    for t, z in ((0.0, 5.0), (13.7, 2.0), (101.1, 12.0)):
        assert SEA.pressure(t, 3.0, -4.0, z) == pytest.approx(SEA.kinematics(t, 3.0, -4.0, z)["pressure_pa"],
                                                             rel=1e-12, abs=1e-9)
    record = np.array([SEA.pressure(t, 0.0, 0.0, 5.0) for t in np.arange(0.0, 3600.0, 0.5)]) / (1025.0 * 9.81)
    assert np.std(record) == pytest.approx(SEA.pressure_head_sigma(5.0), rel=0.08)
    assert 0.25 < SEA.pressure_head_sigma(5.0) < 0.45  # sea state 4 at 5 m: most of a metre peak to peak


def test_the_sensor_reads_the_waves_dynamic_pressure_at_its_port():
    sensors = load_sensor_parameters()
    port = dataclasses.replace(sensors, pressure=dataclasses.replace(sensors.pressure, lever_arm_x=1.0))
    state = [10.0, 20.0, 5.0, 0.0, 0.1, 0.3, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    calm = SensorSuite(port, 0.01, seed=2, water_depth_m=60.0).sample(0, 12.0, state, (0.0, 0.0, 0.0))
    rough = SensorSuite(port, 0.01, seed=2, water_depth_m=60.0, waves=SEA).sample(0, 12.0, state, (0.0, 0.0, 0.0))
    from infante_core.frames import body_to_ned

    offset = body_to_ned((0.0, 0.1, 0.3), (1.0, 0.0, 0.0))
    expected = SEA.pressure(12.0, 10.0 + offset[0], 20.0 + offset[1], 5.0 + offset[2])
    assert rough.pressure_pa - calm.pressure_pa == pytest.approx(expected, rel=1e-9)


def test_the_encounter_frequency_is_higher_into_the_waves_and_lower_with_them():
    from infante_nav.ekf import FilterNoise, NavigationFilter

    base = FilterNoise.from_sensor_parameters(load_sensor_parameters())
    w0 = 0.714
    for direction, faster in ((math.pi, True), (0.0, False)):
        noise = dataclasses.replace(base, wave_frequency_rad_s=w0, wave_direction_rad=direction,
                                    wave_pressure_sigma_m=0.3)
        f = NavigationFilter(noise, (0.0, 0.0, 5.0), (2.0, 0.0, 0.0), 0.0)
        expected = w0 + (1 if faster else -1) * w0 * w0 / 9.81 * 2.0
        assert f.encounter_frequency(0.0, 0.0) == pytest.approx(expected, rel=1e-9)


def _doc(**waves):
    import yaml

    from infante_missions.scenario import config_dir

    document = yaml.safe_load((config_dir("scenarios") / "nav_waves.yaml").read_text())
    document["waves"].update(waves)
    return document


@pytest.mark.parametrize("change, message", [
    ({"sea_state": "ss9"}, r"waves\.sea_state: sea state 'ss9' is not one of"),
    ({"height": 2.0}, r"unknown field\(s\) \['waves\.height'\]"),
    ({"wave_filter": "on"}, r"waves\.wave_filter must be true or false, got 'on'"),
    ({"loads": 1}, r"waves\.loads must be true or false, got 1"),
    ({"direction_rad": float("nan")}, r"waves\.direction_rad"),
])
def test_a_waves_section_that_cannot_be_used_names_the_field(change, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_from_document(_doc(**change), "w.yaml")


def test_waves_need_the_estimate_and_the_ros_stack_refuses_them_by_name():
    document = _doc()
    document["navigation"] = "truth"
    with pytest.raises(ScenarioError, match="waves need navigation: estimated"):
        scenario_from_document(document, "w.yaml")
    with pytest.raises(ScenarioError, match=r"waves are flown on the pure core only"):
        stack_parameters(load_scenario("nav_waves"), "gs", None)


def _run(wave_filter: bool):
    # the plant flat (loads off): all the reading's wave-frequency error is then the pressure's wave head
    scenario = load_scenario("nav_waves")
    scenario = dataclasses.replace(scenario, duration_s=120.0, waves=dict(scenario.waves, wave_filter=wave_filter,
                                                                          loads=False))
    return run_scenario_core(scenario, "gs")


def test_the_wave_states_keep_the_depth_estimate_off_the_waves_and_consistent():
    on, off = _run(True), _run(False)
    ratio = {}
    for name, out in (("on", on), ("off", off)):
        e = out["estimate"]
        keep = e["t"] > 30.0
        raw = np.sqrt(np.nanmean((e["pressure_depth"] - e["true_z"])[keep] ** 2))
        ratio[name] = np.sqrt(np.mean((e["z"] - e["true_z"])[keep] ** 2)) / raw
    assert raw > 0.2  # the reading swings: tenths of a metre RMS
    assert ratio["on"] < 1.0 / 3.0 and ratio["on"] < 0.8 * ratio["off"]
    assert on["navigation"]["nees_mean"] < 12.0 < 20.0 < off["navigation"]["nees_mean"]
    e = on["estimate"]
    assert np.all(np.abs(e["z"] - e["true_z"]) < 3 * e["sigma_z"])
