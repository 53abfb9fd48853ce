"""A filter that a burst cannot force (issue 40): one reading per sensor per stamp, stamps at the sensor's
rate, re-acquisition only on readings that agree over a span of time, GNSS only near the surface, and
every noise floor from the configuration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from infante_nav.ekf import DEFAULT_GATES, FilterNoise, NavigationFilter
from infante_nav.navigator import Navigator

from infante_sim.sensors import load_sensor_parameters

SENSORS = load_sensor_parameters()
NOISE = FilterNoise.from_sensor_parameters(SENSORS)
DATUM = (SENSORS.gnss.datum_latitude, SENSORS.gnss.datum_longitude)
LEVEL = (np.zeros(3), np.array([0.0, 0.0, -NOISE.gravity]))  # at rest: no rate, gravity's reaction


def _filter(depth=0.0):
    return NavigationFilter(NOISE, (0.0, 0.0, depth), (0.0, 0.0, 0.0), 0.0)


def _advance(f, t):
    f.predict(t, *LEVEL, 0.0, 0.0)


def test_a_jump_is_reacquired_after_its_span_of_agreeing_readings_with_the_covariance_it_needs():
    """Pressure readings that say 3 m deeper than the estimate, 10 Hz: rejected for the gate's 5 s, taken
    again at the first reading past 5 s, with the depth's variance widened by the agreed 3 m squared."""
    f = _filter(depth=10.0)
    f.P[2, 2] = 0.01 ** 2  # the filter sure of its depth to 1 cm: a 3 m reading is 300 sigma off
    rho_g = NOISE.water_density * NOISE.gravity
    p = NOISE.atmosphere_pa + rho_g * 13.0
    fused_at = None
    for k in range(1, 101):
        t = 0.1 * k
        _advance(f, t)
        variance_before = f.P[2, 2]
        if f.correct_pressure(p):
            fused_at = t
            break
    span = DEFAULT_GATES["pressure"].reacquire_span_s
    assert fused_at == pytest.approx(0.1 + span, abs=1e-9)  # the first reading 5 s after the first rejection
    c = f.counts["pressure"]
    assert (c.rejected, c.reacquired, c.fused) == (50, 1, 1)
    assert f.x[2] == pytest.approx(13.0, abs=0.05)
    # widened by (3 m)^2 before the update: the posterior is the sensor's, not the old filter's confidence
    sigma_sensor2 = (NOISE.pressure_noise_pa / rho_g) ** 2
    prior = variance_before + 3.0 ** 2
    assert f.P[2, 2] == pytest.approx(prior * sigma_sensor2 / (prior + sigma_sensor2), rel=0.02)


def test_a_burst_however_long_spans_no_time_and_is_never_reacquired():
    f = _filter(depth=10.0)
    _advance(f, 0.1)
    p = NOISE.atmosphere_pa + NOISE.water_density * NOISE.gravity * 60.0
    results = [f.correct_pressure(p) for _ in range(10_000)]  # one instant: the count a burst can fill
    assert not any(results) and f.counts["pressure"].reacquired == 0 and f.x[2] == pytest.approx(10.0, abs=1e-6)


def test_readings_that_scatter_are_outliers_and_are_never_reacquired():
    """Two sources 20 m apart in turn for 20 s: each far off the estimate, not agreeing with each other."""
    f = _filter(depth=10.0)
    rho_g = NOISE.water_density * NOISE.gravity
    for k in range(1, 201):
        _advance(f, 0.1 * k)
        assert not f.correct_pressure(NOISE.atmosphere_pa + rho_g * (30.0 if k % 2 else 50.0))
    assert f.counts["pressure"].reacquired == 0 and f.x[2] == pytest.approx(10.0, abs=1e-3)


def test_a_gnss_fix_is_taken_only_while_the_estimate_puts_the_antenna_near_the_surface():
    for depth, taken in ((15.0, False), (0.1, True)):
        nav = Navigator(NOISE, DATUM, (0.0, 0.0, depth), (1.0, 0.0, 0.0), 0.0, initial_position_sigma_m=0.05)
        nav.imu(0.0, *LEVEL, (0.0, 0.0, 0.0))
        # a fix 3 m north: inside the gate at the surface (1 sigma 2.5 m)
        lat = DATUM[0] + 3.0 / 111_320.0
        assert nav.gnss(0.0, lat, DATUM[1], 2.5) is taken
        if not taken:
            assert "the estimate puts the antenna 15.00 m deep" in nav.last_refusal


def test_no_message_sets_a_noise_below_the_configuration():
    """A fix that claims 1 cm is fused at the datasheet's 2.5 m; one that says 10 m at 10 m."""
    floor = NOISE.gnss_horizontal_noise
    gains = {}
    for claimed in (0.01, None, floor, 10.0):
        f = _filter()
        _advance(f, 0.01)
        f.P[0, 0] = 4.0
        before = f.P[0, 0]
        assert f.correct_gnss(1.0, 0.0, claimed)
        gains[claimed] = (before - f.P[0, 0]) / before  # the share of the prior removed: K
    assert gains[0.01] == pytest.approx(gains[None]) == pytest.approx(gains[floor])
    assert gains[10.0] < 0.5 * gains[None]
    for claimed, expected_sigma in ((1e-6, math.hypot(NOISE.dvl_scale_noise * 2.0, NOISE.dvl_offset_noise)),
                                    (0.5, 0.5)):
        f = _filter()
        f.x[3] = 2.0
        _advance(f, 0.01)
        f.P[3, 3] = 1.0
        assert f.correct_dvl((2.0, 0.0, 0.0), claimed)
        assert f.P[3, 3] == pytest.approx(expected_sigma ** 2 / (1.0 + expected_sigma ** 2), rel=0.05)


def test_one_reading_per_sensor_per_stamp_and_stamps_at_the_sensors_rate():
    nav = Navigator(NOISE, DATUM, (0.0, 0.0, 20.0), (2.0, 0.0, 0.0), 0.0)
    assert nav.imu(0.0, *LEVEL, (0.0, 0.0, 0.0))  # the first reading at the filter's start time
    assert not nav.imu(0.0, *LEVEL, (0.0, 0.0, 0.0)) and "a second reading for the instant" in nav.last_refusal
    assert nav.imu(0.01, *LEVEL, (0.0, 0.0, 0.0))
    fused = [nav.dvl(0.01, (2.0, 0.0, 0.0)) for _ in range(30)]  # 30 readings sharing one stamp
    assert fused[0] and not any(fused[1:]) and nav.refused["dvl"] == 29
    assert "the sensor reads every 0.2 s" in nav.last_refusal
    taken = []
    for k in range(2, 12):  # a DVL stamped every IMU step (100 Hz) where it reads at 5 Hz
        nav.imu(0.01 * k, *LEVEL, (0.0, 0.0, 0.0))
        taken.append(nav.dvl(0.01 * k, (2.0, 0.0, 0.0)))
    # refused until half its period (0.1 s) after the last one taken (0.01 s): 0.02 .. 0.10 s
    assert taken == [False] * 9 + [True] and nav.refused["dvl"] == 29 + 9
    for k in range(12, 32):
        nav.imu(0.01 * k, *LEVEL, (0.0, 0.0, 0.0))
    assert nav.dvl(0.31, (2.0, 0.0, 0.0))  # a period later: taken
