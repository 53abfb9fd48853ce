"""The compiled navigation filter (numba) against its oracle, the numpy reference arithmetic.

The reference filter is judged against the truth elsewhere (test_navigation: NEES, drift, gates);
here the compiled kernels must give the reference's state and covariance to 1e-12 over dispersed
estimates, readings and covariances, through every kind of correction and through the gates'
decisions, and the filter must use them by default.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from infante_core.errors import InputError
from infante_nav import compiled_ekf
from infante_nav.ekf import FilterNoise, NavigationFilter
from infante_nav.navigator import Navigator

from infante_sim.sensors import load_sensor_parameters

NOISE = FilterNoise.from_sensor_parameters(load_sensor_parameters())


def _pair(rng):
    """Two filters with the same dispersed estimate and a dispersed (positive definite) covariance."""
    p0, v0, psi0 = rng.normal(0, 50, 3), rng.normal([1.5, 0, 0], 0.5), rng.uniform(-math.pi, math.pi)
    filters = [NavigationFilter(NOISE, p0, v0, psi0, kernel=kind) for kind in ("numpy", "compiled")]
    A = rng.normal(0.0, 0.05, (12, 12))
    P = A @ A.T + np.diag(rng.uniform(1e-6, 1e-2, 12))
    x = filters[0].x + rng.normal(0.0, [1, 1, 1, .1, .1, .1, .3, 1e-3, 1e-3, 1e-3, 1e-5, 1e-2])
    for f in filters:
        f.P, f.x = P.copy(), x.copy()
    return filters


def _worst(a: NavigationFilter, b: NavigationFilter) -> float:
    scale_x = np.maximum(1.0, np.abs(a.x))
    scale_p = np.abs(a.P).max()
    return max(float(np.max(np.abs(a.x - b.x) / scale_x)), float(np.max(np.abs(a.P - b.P)) / scale_p),
               float(np.max(np.abs(a.rate_body - b.rate_body))))


def test_the_compiled_prediction_is_the_reference_to_1e_12():
    rng = np.random.default_rng(3)
    worst = 0.0
    for case in range(400):
        ref, fast = _pair(rng)
        if case % 2:  # no prior uncertainty: P after the step is Q alone, so every term of Q is compared
            for f in (ref, fast):
                f.P = np.zeros((12, 12))
        rate, force = rng.normal(0, 0.3, 3), rng.normal([0, 0, -9.81], 1.0)
        phi, theta = rng.normal(0, 0.3), rng.uniform(-1.3, 1.3)
        dt = rng.choice([0.01, 0.02, 0.1, 0.5])
        for f in (ref, fast):
            f.predict(dt, rate, force, phi, theta)
        worst = max(worst, _worst(ref, fast))
        assert ref.euler == pytest.approx(fast.euler, abs=1e-12)
    assert worst < 1e-12, worst


@pytest.mark.parametrize("sensor", ["dvl", "pressure", "heading", "gnss"])
def test_the_compiled_correction_is_the_reference_to_1e_12_and_gates_alike(sensor):
    rng = np.random.default_rng(11)
    worst, decisions = 0.0, []
    for _ in range(300):
        ref, fast = _pair(rng)
        if sensor == "dvl":
            z = ref.x[3:6] + rng.normal(0, 0.05, 3)
            fused = [f.correct_dvl(z) for f in (ref, fast)]
        elif sensor == "pressure":
            p = NOISE.atmosphere_pa + NOISE.water_density * NOISE.gravity * (ref.x[2] + rng.normal(0, 0.5))
            fused = [f.correct_pressure(p) for f in (ref, fast)]
        elif sensor == "heading":
            z = ref.x[6] + ref.x[11] + rng.normal(0, 0.3)
            fused = [f.correct_heading(z) for f in (ref, fast)]
        else:
            ne = ref.x[0:2] + rng.normal(0, 3.0, 2)
            fused = [f.correct_gnss(ne[0], ne[1]) for f in (ref, fast)]
        assert fused[0] == fused[1]
        decisions.append(fused[0])
        assert ref.last_nis[sensor] == pytest.approx(fast.last_nis[sensor], rel=1e-12)
        worst = max(worst, _worst(ref, fast))
    assert worst < 1e-12, worst
    assert any(decisions), "no reading was fused: the comparison saw only the gate"


def test_a_lawnmower_minute_of_real_readings_gives_the_same_estimate_on_both_kernels():
    from infante_sim.params import load_parameters
    from infante_sim.sensors import SensorSuite
    from infante_sim.simulator import Simulator

    sensors = load_sensor_parameters()
    sim = Simulator(load_parameters(), initial_depth=20.0)
    suite = SensorSuite(sensors, sim.dt, 5, None, 100.0, sim.params.gravity)
    s = sim.state
    navigators = [Navigator(NOISE, (sensors.gnss.datum_latitude, sensors.gnss.datum_longitude), s[0:3],
                            s[6:9], s[5], sim.time) for _ in range(2)]
    navigators[0].filter = NavigationFilter(NOISE, s[0:3], s[6:9], s[5], sim.time, kernel="numpy")
    navigators[1].filter = NavigationFilter(NOISE, s[0:3], s[6:9], s[5], sim.time, kernel="compiled")
    for k in range(1, 6001):
        sim.apply_command([0.05 * math.sin(0.01 * k), 0.05 * math.sin(0.01 * k), 0.1, 2000.0])
        sim.step()
        readings = suite.sample(k, sim.time, sim.state, sim.current_body())
        for nav in navigators:
            nav.feed(readings)
    a, b = (nav.filter for nav in navigators)
    assert a.counts == b.counts and a.counts["dvl"].fused > 0
    assert np.max(np.abs(a.x - b.x)) < 1e-9 and np.max(np.abs(a.P - b.P)) < 1e-12


def test_the_filter_is_compiled_by_default_and_a_bad_kernel_is_named(monkeypatch):
    monkeypatch.delenv("INFANTE_EKF", raising=False)
    assert NavigationFilter(NOISE, (0, 0, 0), (1, 0, 0), 0.0).kernel == "compiled"
    monkeypatch.setenv("INFANTE_EKF", "numpy")
    assert NavigationFilter(NOISE, (0, 0, 0), (1, 0, 0), 0.0).kernel == "numpy"
    monkeypatch.setenv("INFANTE_EKF", "fortran")
    with pytest.raises(InputError, match="'fortran'.*INFANTE_EKF"):
        NavigationFilter(NOISE, (0, 0, 0), (1, 0, 0), 0.0)
    assert compiled_ekf.filter_kind("numpy") == "numpy"


def test_the_compiled_wrap_is_the_frames_wrap_bit_for_bit():
    from infante_core.frames import wrap_angle

    values = np.concatenate([np.random.default_rng(1).normal(0, 20, 2000),
                             [0.0, math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 2 * math.pi, 1e-300, -1e-300]])
    for a in values:
        assert compiled_ekf.wrap_angle(a) == wrap_angle(a), a
