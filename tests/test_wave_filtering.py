"""The controllers' wave filter (issue 44), and a pure-core run that loses its vehicle saying so.

The separator is held to what it is for: a depth that is a slow manoeuvre plus the first-order
motion of a vehicle meeting a sea comes out as the manoeuvre, within a fraction of the waves' swing,
and its rate without the waves' (the encounter frequency is the operator's, from the sea's peak and
the vehicle's course). Closed loop, the same run with and without it: the fins' activity in the
wave band falls. A run on the pure core that leaves the envelope is failed, as the ROS stack's is.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from infante_core.samples import OdometrySample
from infante_nav.wave_separation import (
    SeparationSettings,
    WaveSeparator,
    encounter_frequency,
    wave_motion_sigmas,
)

from infante_missions.campaign import envelope_breach, judge, margin
from infante_sim.waves import WaveField, sea_state


def _encountered(sea: WaveField, direction: float, t: float, speed: float = 2.0, depth: float = 5.0):
    """The water's vertical excursion and its rate [m, m/s, down] met by a vehicle going north at ``speed``."""
    phase = sea.w * t - sea.k * speed * t * np.cos(sea.beta) + sea.eps
    amplitude = sea.a * np.exp(-sea.k * depth)
    rate = sea.w - sea.k * speed * np.cos(sea.beta)
    return float(-np.sum(amplitude * np.cos(phase))), float(np.sum(amplitude * np.sin(phase) * rate))


@pytest.mark.parametrize("direction", [math.pi, 0.0])
def test_the_separator_gives_the_manoeuvre_without_the_waves(direction):
    sea = WaveField.realise(sea_state("ss4", mean_direction_rad=direction, seed=2))
    heave, slope = wave_motion_sigmas(sea, 5.0)
    separator = WaveSeparator(SeparationSettings(sea.peak_frequency(), direction, heave, slope, channels="depth"))
    raw, separated, rates = [], [], []
    for i in range(3000):
        t = 0.1 * i
        wave, wave_rate = _encountered(sea, direction, t)
        slow, slow_rate = 5.0 + 1.5 * math.sin(0.02 * t), 1.5 * 0.02 * math.cos(0.02 * t)  # a slow depth change
        out = separator.update(OdometrySample(t, 2.0 * t, 0.0, slow + wave, 0.0, 0.0, 0.0, 2.0, 0.0,
                                              slow_rate + wave_rate, 0.0, 0.0, 0.0))
        if t > 30.0:
            raw.append(wave)
            separated.append(out.z - slow)
            rates.append((out.w - slow_rate, wave_rate))
    raw_rms = float(np.sqrt(np.mean(np.square(raw))))
    assert 0.15 < raw_rms < 0.5  # sea state 4 at 5 m: tenths of a metre
    # the lag the loops can live with (the defaults) leaves about half of the swing; a pass-through leaves all
    assert float(np.sqrt(np.mean(np.square(separated)))) < 0.65 * raw_rms
    rate_error, wave_rate = np.array(rates).T
    assert float(np.sqrt(np.mean(rate_error ** 2))) < 0.6 * float(np.sqrt(np.mean(wave_rate ** 2)))
    expected = encounter_frequency(sea.peak_frequency(), direction, 2.0, 0.0)
    assert separator.encounter_rad_s == pytest.approx(expected, rel=1e-12)
    assert (expected > sea.peak_frequency()) == (direction == math.pi)  # head seas are met faster


def test_the_separator_leaves_a_calm_sea_s_manoeuvre_as_it_is_within_its_lag():
    settings = SeparationSettings(0.7, 0.0, 0.3, 0.02, channels="depth_pitch")
    separator = WaveSeparator(settings)
    w_body = (0.05 + 2.0 * math.sin(0.035)) / math.cos(0.035)  # z_dot = -u sin(theta) + w cos(theta) = 5 cm/s
    for i in range(2000):
        t = 0.1 * i
        z = 5.0 + 0.05 * t  # a steady descent at 5 cm/s, pitched 2 degrees
        out = separator.update(OdometrySample(t, 2.0 * t, 0.0, z, 0.0, 0.035, 0.0, 2.0, 0.0, w_body, 0.0, 0.0, 0.0))
    assert out.z == pytest.approx(z, abs=0.02)
    assert out.theta == pytest.approx(0.035, abs=1e-3)
    assert out.w == pytest.approx(w_body, abs=0.01)


@pytest.mark.parametrize("field, value", [("heave_sigma_m", 0.0), ("peak_frequency_rad_s", float("nan")),
                                          ("depth_noise_m", -1.0), ("channels", "all")])
def test_separation_settings_out_of_range_are_named(field, value):
    good = dict(peak_frequency_rad_s=0.7, wave_direction_rad=0.0, heave_sigma_m=0.3, pitch_sigma_rad=0.02)
    with pytest.raises(ValueError, match=field):
        SeparationSettings(**dict(good, **{field: value}))


def test_a_stamp_that_goes_back_does_not_move_the_separator_backwards():
    separator = WaveSeparator(SeparationSettings(0.7, 0.0, 0.3, 0.02))
    sample = OdometrySample(10.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    first = separator.update(sample)
    again = separator.update(dataclasses.replace(sample, time=3.0))  # a stale sample: no step taken
    assert math.isfinite(again.z) and abs(again.z - first.z) < 0.1


def test_a_pure_core_run_that_leaves_its_envelope_is_failed():
    t = np.arange(0.0, 10.0, 0.01)
    inside = {"t": t, "z": np.full_like(t, 5.0), "theta": np.zeros_like(t)}
    envelope = {"max_pitch_rad": 1.0, "above_surface_m": 1.0, "silent_s": 3.0}
    assert envelope_breach(inside, envelope, 500.0) == ""
    pitched = dict(inside, theta=np.where(t > 4.0, -1.2, 0.0))
    reason = envelope_breach(pitched, envelope, 500.0)
    assert reason.startswith("pitch -1.200 rad beyond +/- 1 rad at t = 4.0")
    deep = dict(inside, z=np.where(t > 7.0, 600.0, 5.0))
    assert "below the depth rating" in envelope_breach(deep, envelope, 500.0)
    broached = dict(inside, z=np.where(t > 2.0, -1.5, 5.0))
    assert "above the surface" in envelope_breach(broached, envelope, 500.0)
    metrics = {"depth_error_max_m": 0.1, "lost": reason}
    assert judge(metrics, {"depth_error_max_m": {"max": 1.0}}) == [f"lost the vehicle ({reason})"]
    assert margin(metrics, {"depth_error_max_m": {"max": 1.0}}) == math.inf


def test_the_controllers_are_given_the_separated_depth_only_with_the_wave_filter():
    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario

    scenario = load_scenario("nav_waves")
    runs = {}
    for wave_filter in (True, False):
        runs[wave_filter] = run_scenario_core(dataclasses.replace(
            scenario, duration_s=60.0, waves=dict(scenario.waves, wave_filter=wave_filter)), "mpc")["estimate"]
    off, on = runs[False], runs[True]
    assert np.array_equal(off["controller_z"], off["z"])  # no filter: the estimate as it is
    keep = on["t"] > 20.0
    taken_out = on["z"][keep] - on["controller_z"][keep]
    assert float(np.std(taken_out)) > 0.1  # the waves' part of the depth, tenths of a metre, left out
    assert float(np.std(on["controller_z"][keep])) < float(np.std(on["z"][keep]))


def _sea_campaign(**waves):
    import yaml

    from infante_missions.campaign import campaign_from_document
    from infante_missions.scenario import config_dir

    doc = yaml.safe_load((config_dir("campaigns") / "sea.yaml").read_text())
    if waves:
        doc["dispersions"]["waves"] = waves
    return campaign_from_document(doc, "sea.yaml")


@pytest.mark.parametrize("waves, message", [
    ({"hs_m": [1.0, 2.0]}, r"dispersions\.waves\.hs_m \[1\.0, 2\.0\] leaves scenario 'nav_waves''s sea state ss4"),
    ({"tp_s": [9.0, 7.0]}, r"dispersions\.waves\.tp_s must be \[low, high\] with low <= high"),
    ({"tp_s": 8.0}, r"dispersions\.waves\.tp_s must be a range \[low, high\], got 8\.0"),
    ({"height": [1, 2]}, r"dispersions\.waves"),
])
def test_a_wave_dispersion_that_cannot_be_flown_is_named(waves, message):
    from infante_missions.campaign import CampaignError

    with pytest.raises(CampaignError, match=message):
        _sea_campaign(**waves)


def test_a_sea_campaign_draws_its_waves_per_run_and_flies_them():
    from infante_missions.campaign import dispersed_scenario, draw_run, run_one, scenario_waves

    campaign = _sea_campaign()
    draws = [draw_run(campaign, i) for i in range(30)]
    for d in draws:
        assert 1.25 <= d.waves["hs_m"] <= 2.5 and 6.1 <= d.waves["tp_s"] <= 15.2
    assert len({d.waves["seed"] for d in draws}) == 30  # each run its own realisation
    assert draw_run(campaign, 3) == draws[3]
    scenario = dispersed_scenario(campaign.scenario("nav_waves"), campaign, draws[3])
    sea = scenario_waves(scenario)
    assert 4.0 * math.sqrt(np.sum(sea.a ** 2) / 2.0) == pytest.approx(draws[3].waves["hs_m"], rel=0.05)
    row = run_one(dataclasses.replace(campaign, scenarios=(dataclasses.replace(
        campaign.scenario("nav_waves"), duration_s=60.0),)), "nav_waves", "mpc", 3)
    assert row["wave_hs_m"] == draws[3].waves["hs_m"] and row["wave_tp_s"] == draws[3].waves["tp_s"]
    assert math.isfinite(row["pitch_max_abs_rad"])
