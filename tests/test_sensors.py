"""Navigation sensor models (issue 25, first part): their statistics are the ones the YAML states,
their failures happen where they should, and the file is checked entry by entry."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from infante_sim.sensors import (
    DvlModel,
    GnssModel,
    ImuModel,
    PressureModel,
    SensorConfigError,
    default_sensors_file,
    load_sensor_parameters,
    sensor_parameters_from_document,
    specific_force,
)

S = load_sensor_parameters()


def test_every_entry_has_a_value_a_unit_and_a_source():
    doc = yaml.safe_load(default_sensors_file().read_text(encoding="utf-8"))
    for section, entries in doc["sensors"].items():
        for name, entry in entries.items():
            assert {"value", "unit", "source"} <= set(entry), (section, name)
            assert entry["source"] in ("datasheet_class", "assumption"), (section, name)


@pytest.mark.parametrize("section, name, value, needle", [
    ("dvl", "scale_noise", -0.1, "sensors.dvl.scale_noise = -0.1"),
    ("imu", "rate_hz", 0.0, "sensors.imu.rate_hz = 0.0 Hz must be > 0"),
    ("pressure", "water_density", float("nan"), "sensors.pressure.water_density = nan is not a finite number"),
])
def test_a_bad_entry_is_named_with_its_value(section, name, value, needle):
    doc = yaml.safe_load(default_sensors_file().read_text(encoding="utf-8"))
    bad = copy.deepcopy(doc)
    bad["sensors"][section][name]["value"] = value
    with pytest.raises(SensorConfigError, match=needle.replace(".", r"\.")):
        sensor_parameters_from_document(bad)
    del bad["sensors"][section][name]
    with pytest.raises(SensorConfigError, match=f"sensors.{section}.{name} needs value, unit and source"):
        sensor_parameters_from_document(bad)


def test_the_gyro_noise_and_bias_walk_are_what_the_datasheet_figures_say():
    """Per-sample white noise N / sqrt(dt); the bias random walk's variance K^2 t, over 400 seeded units."""
    imu = ImuModel(S.imu, S.ahrs, seed=1)
    zero = np.zeros(3)
    rates = np.array([imu.measure(zero, zero, zero).angular_rate for _ in range(20000)])
    white = S.imu.gyro_noise_density / math.sqrt(1.0 / S.imu.rate_hz)
    assert np.std(np.diff(rates[:, 0])) / math.sqrt(2) == pytest.approx(white, rel=0.05)
    walked = []
    for seed in range(400):
        unit = ImuModel(S.imu, S.ahrs, seed=seed)
        start = unit.gyro_bias.copy()
        for _ in range(1000):  # 10 s
            unit.gyro_bias = unit.gyro_bias + unit.rng.normal(0.0, S.imu.gyro_bias_random_walk * math.sqrt(unit.dt), 3)
        walked.append(unit.gyro_bias - start)
    assert np.var(np.array(walked)) == pytest.approx(S.imu.gyro_bias_random_walk ** 2 * 10.0, rel=0.15)


def test_a_level_accelerometer_at_rest_reads_minus_g_and_a_bias_step_shows():
    assert specific_force(np.zeros(3), 0.0, 0.0).tolist() == [0.0, 0.0, -9.81]
    pitched = specific_force(np.zeros(3), 0.0, 0.3)
    assert pitched[0] == pytest.approx(9.81 * math.sin(0.3)) and pitched[2] == pytest.approx(-9.81 * math.cos(0.3))
    imu = ImuModel(S.imu, S.ahrs, seed=2)
    before = np.mean([imu.measure(np.zeros(3), np.zeros(3), np.zeros(3)).angular_rate[2] for _ in range(2000)])
    imu.step_gyro_bias([0.0, 0.0, 0.01])
    after = np.mean([imu.measure(np.zeros(3), np.zeros(3), np.zeros(3)).angular_rate[2] for _ in range(2000)])
    assert after - before == pytest.approx(0.01, abs=5e-4)


def test_the_ahrs_heading_carries_its_own_bias_and_wraps():
    imu = ImuModel(S.imu, S.ahrs, seed=3)
    headings = np.array([imu.measure(np.zeros(3), np.zeros(3), [0.0, 0.0, 0.5]).euler[2] for _ in range(4000)])
    assert np.mean(headings) - 0.5 == pytest.approx(imu.heading_bias, abs=3e-4)
    assert np.std(headings) == pytest.approx(S.ahrs.heading_noise, rel=0.05)
    near_pi = imu.measure(np.zeros(3), np.zeros(3), [0.0, 0.0, math.pi - 1e-4]).euler[2]
    assert -math.pi <= near_pi <= math.pi
    rolled_over = imu.measure(np.zeros(3), np.zeros(3), [4.0, 0.0, 0.5]).euler[0]  # a hull rolled past 180 deg
    assert rolled_over == pytest.approx(4.0 - 2 * math.pi, abs=0.01)


def test_the_dvl_loses_the_bottom_above_its_range_and_in_a_dropout():
    dvl = DvlModel(S.dvl, seed=4, dropouts=((100.0, 160.0),))
    v = np.array([2.0, 0.1, 0.0])
    assert dvl.measure(0.0, v, S.dvl.bottom_lock_range + 1.0) is None
    assert dvl.measure(120.0, v, 20.0) is None and dvl.measure(160.0, v, 20.0) is not None
    readings = np.array([dvl.measure(0.0, v, 20.0) for _ in range(5000)])
    expected = math.hypot(S.dvl.scale_noise * np.linalg.norm(v), S.dvl.offset_noise)  # 0.3 % of 2 m/s, 2 mm/s
    assert np.std(readings[:, 0]) == pytest.approx(expected, rel=0.05)
    assert np.mean(readings, axis=0) == pytest.approx(v, abs=5e-4)
    with pytest.raises(SensorConfigError, match="dropout"):
        DvlModel(S.dvl, dropouts=((10.0, 5.0),))


def test_pressure_is_the_hydrostatic_column_and_an_outlier_burst_is_exactly_its_count():
    """rho g z above the stated atmosphere; 10 readings at +5 m from t = 30 s, then the truth again."""
    sensor = PressureModel(S.pressure, seed=5, outliers=((30.0, 10, 5.0),))
    assert sensor.pressure_at(10.0) == pytest.approx(101325.0 + 1025.0 * 9.81 * 10.0)
    assert sensor.depth_from(sensor.pressure_at(37.5)) == pytest.approx(37.5)
    depths = [sensor.depth_from(sensor.measure(t, 10.0)) for t in np.arange(0.0, 60.0, 0.1)]
    off = [abs(d - 10.0) > 1.0 for d in depths]
    assert sum(off) == 10 and off.index(True) == 300  # the first at 30 s
    calm = np.array(depths[:300])
    assert np.std(calm) == pytest.approx(S.pressure.noise_pa / (1025.0 * 9.81), rel=0.15)  # 7 cm of water


def test_gnss_fixes_only_at_the_surface_and_round_trips_the_datum():
    gnss = GnssModel(S.gnss, seed=6)
    assert gnss.measure(100.0, 50.0, 5.0) is None and gnss.measure(100.0, 50.0, math.nan) is None
    fixes = np.array([gnss.to_ned(*gnss.measure(100.0, 50.0, 0.0)) for _ in range(4000)])
    assert np.mean(fixes, axis=0) == pytest.approx([100.0, 50.0], abs=0.15)
    assert np.std(fixes[:, 0]) == pytest.approx(S.gnss.horizontal_noise, rel=0.05)
    lat, lon = gnss.to_geodetic(1000.0, -2000.0)
    assert gnss.to_ned(lat, lon) == pytest.approx((1000.0, -2000.0), abs=1e-6)


def test_each_sensor_is_reproducible_from_its_seed():
    a, b = DvlModel(S.dvl, seed=9), DvlModel(S.dvl, seed=9)
    v = np.array([2.0, 0.0, 0.0])
    assert np.array_equal(a.measure(0.0, v, 10.0), b.measure(0.0, v, 10.0))
    other = DvlModel(S.dvl, seed=10).measure(0.0, v, 10.0)
    assert not np.array_equal(other, DvlModel(S.dvl, seed=9).measure(0.0, v, 10.0))


def test_the_dvl_error_models_are_off_by_default_and_each_enters_as_a_real_unit_makes_it():
    import dataclasses
    import math

    from infante_sim.sensors import DvlModel, load_sensor_parameters

    base = load_sensor_parameters().dvl
    assert not base.errors_on()
    v, omega = np.array([2.0, 0.1, -0.05]), np.array([0.0, 0.02, 0.1])

    def reading(**errors):
        return DvlModel(dataclasses.replace(base, **errors)).error_model(v, omega)

    assert np.allclose(reading(), v)  # off: the velocity itself
    assert np.allclose(reading(scale_factor=0.003), 1.003 * v)
    yawed = reading(misalignment_yaw=math.radians(0.5))  # the DVL's x turned 0.5 deg to starboard
    c, s = math.cos(math.radians(0.5)), math.sin(math.radians(0.5))
    assert np.allclose(yawed, [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]])
    assert np.isclose(np.linalg.norm(yawed), np.linalg.norm(v))  # a rotation: the speed kept
    arm = reading(lever_arm_x=1.0, lever_arm_z=0.3)  # the transducer 1 m forward, 0.3 m down
    assert np.allclose(arm, v + np.cross(omega, [1.0, 0.0, 0.3]))
    assert np.allclose(reading(sound_speed_error=5.0), v * 1505.0 / 1500.0)  # set for 1505 in water of 1500
    pitched = reading(misalignment_pitch=math.radians(1.0))
    assert pitched[2] > v[2] + 0.03  # nose-up mounting: forward speed leaks into the DVL's down axis


def test_a_sensors_file_without_the_error_entries_loads_them_off_and_a_bad_one_is_named(tmp_path):
    import yaml

    from infante_sim.sensors import SensorConfigError, default_sensors_file, load_sensor_parameters

    doc = yaml.safe_load(default_sensors_file().read_text())
    for name in ("scale_factor", "misalignment_yaw", "lever_arm_x", "sound_speed_error", "sound_speed"):
        doc["sensors"]["dvl"].pop(name)
    (tmp_path / "old.yaml").write_text(yaml.safe_dump(doc))
    assert not load_sensor_parameters(tmp_path / "old.yaml").dvl.errors_on()
    doc["sensors"]["dvl"]["misalignment_roll"]["value"] = -0.01  # signed: accepted
    (tmp_path / "signed.yaml").write_text(yaml.safe_dump(doc))
    assert load_sensor_parameters(tmp_path / "signed.yaml").dvl.misalignment_roll == -0.01
    doc["sensors"]["dvl"]["misalignment_roll"]["value"] = float("nan")
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(SensorConfigError, match="sensors.dvl.misalignment_roll"):
        load_sensor_parameters(tmp_path / "bad.yaml")
