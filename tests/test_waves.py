"""The wave model (infante_sim.waves): spectra, the realisation, linear-wave kinematics, the named sea states."""

from __future__ import annotations

import math

import numpy as np
import pytest

from infante_sim.waves import RHO, G, SeaState, SeaStateError, WaveField, sea_state, wave_number


@pytest.mark.parametrize("spectrum, gamma", [("pierson_moskowitz", 1.0), ("jonswap", 3.3)])
def test_the_spectrum_carries_the_significant_height_and_peaks_at_the_peak_period(spectrum, gamma):
    sea = SeaState(hs_m=1.9, tp_s=8.8, spectrum=spectrum, gamma=gamma)
    w = np.linspace(0.01, 8.0, 200_001)
    s = sea.density(w)
    m0 = np.trapezoid(s, w)
    assert abs(4.0 * math.sqrt(m0) - 1.9) < 0.02 * 1.9  # Hs = 4 sqrt(m0) (Goda's A_gamma: within 2 %)
    assert abs(w[np.argmax(s)] - 2 * math.pi / 8.8) < 0.005


def test_the_realised_sea_has_the_spectrum_height_and_repeats_with_its_seed():
    sea = SeaState(hs_m=1.9, tp_s=8.8, components=200, seed=4)
    field = WaveField.realise(sea)
    assert np.isclose(4.0 * math.sqrt(np.sum(field.a ** 2) / 2.0), 1.9, rtol=0.03)  # the components' variance
    t = np.arange(0.0, 3600.0, 0.5)
    eta = np.array([field.elevation(x) for x in t])
    assert abs(4.0 * eta.std() - 1.9) < 0.15 * 1.9  # an hour of the surface: Hs within sampling error
    again = WaveField.realise(sea)
    assert np.array_equal(again.a, field.a) and np.array_equal(again.eps, field.eps)
    other = WaveField.realise(SeaState(hs_m=1.9, tp_s=8.8, components=200, seed=5))
    assert not np.array_equal(other.eps, field.eps)


def _one(a: float = 0.5, period_s: float = 8.0, beta: float = 0.0, depth: float = math.inf) -> WaveField:
    w = np.array([2 * math.pi / period_s])
    return WaveField(w, wave_number(w, depth), np.array([a]), np.array([beta]), np.array([0.0]), depth)


@pytest.mark.parametrize("depth", [0.0, 5.0, 20.0])
def test_one_component_against_the_analytical_linear_wave(depth):
    """Amplitude a w e^(-kz), the horizontal velocity in phase with the crest, the vertical a quarter period
    ahead, the dynamic pressure rho g a e^(-kz) in phase: over a period, at three depths."""
    field = _one()
    w, k = field.w[0], field.k[0]
    t = np.linspace(0.0, 8.0, 801)
    rows = [field.kinematics(x, 0.0, 0.0, depth) for x in t]
    u = np.array([r["velocity_ned"][0] for r in rows])
    down = np.array([r["velocity_ned"][2] for r in rows])
    p = np.array([r["pressure_pa"] for r in rows])
    eta = np.array([field.elevation(x) for x in t])
    decay = math.exp(-k * depth)
    assert np.allclose(u, 0.5 * w * decay * np.cos(w * t), atol=1e-12)
    assert np.allclose(-down, 0.5 * w * decay * np.sin(w * t), atol=1e-12)  # up = sin: a quarter period on
    assert np.allclose(p, RHO * G * 0.5 * decay * np.cos(w * t), atol=1e-9)
    assert np.allclose(eta, 0.5 * np.cos(w * t))
    acc = np.array([r["acceleration_ned"][0] for r in rows])
    assert np.allclose(acc[1:-1], np.gradient(u, t)[1:-1], atol=1e-4 * 0.5 * w * w)  # d/dt of the velocity
    assert abs(k - w ** 2 / G) < 1e-12


def test_the_kinematics_are_linear_in_the_amplitude_and_go_where_the_waves_go():
    a, b = _one(a=0.5, beta=math.radians(30.0)), _one(a=1.0, beta=math.radians(30.0))
    ka, kb = a.kinematics(1.3, 4.0, -2.0, 3.0), b.kinematics(1.3, 4.0, -2.0, 3.0)
    assert np.allclose(2.0 * ka["velocity_ned"], kb["velocity_ned"]) and math.isclose(2 * ka["pressure_pa"],
                                                                                      kb["pressure_pa"])
    v = ka["velocity_ned"][:2]
    assert abs(math.atan2(v[1], v[0]) - math.radians(30.0)) < 1e-9 or abs(math.atan2(-v[1], -v[0]) -
                                                                          math.radians(30.0)) < 1e-9


def test_finite_depth_dispersion_and_its_deep_water_limit():
    w = np.array([0.3, 0.7, 1.2])
    for h in (5.0, 30.0):
        k = wave_number(w, h)
        assert np.allclose(G * k * np.tanh(k * h), w ** 2, rtol=1e-10)
    assert np.allclose(wave_number(w, 5000.0), w ** 2 / G, rtol=1e-9)


def test_named_sea_states_and_bad_values_say_the_field():
    ss4 = sea_state("ss4")
    assert (ss4.hs_m, ss4.tp_s) == (1.88, 8.8) and sea_state("ss4", hs_m=1.9).hs_m == 1.9
    with pytest.raises(SeaStateError, match="ss4: hs 3 is outside its range"):
        sea_state("ss4", hs_m=3.0)
    with pytest.raises(SeaStateError, match="not one of"):
        sea_state("ss9")
    for field, value in (("hs_m", float("nan")), ("tp_s", 0.5), ("spectrum", "bretschneider"), ("components", 0),
                         ("water_depth_m", -3.0)):
        with pytest.raises(SeaStateError, match=field):
            SeaState(**{field: value})
    spread = WaveField.realise(SeaState(spreading_s=4.0, directions=24, components=30))
    assert len(spread.a) == 720 and np.isclose(4 * math.sqrt(np.sum(spread.a ** 2) / 2), 1.88, rtol=0.03)
