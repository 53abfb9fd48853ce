"""The loop as a user flies it: sensor noise on the path, the crab filter, the metrics that tell a
step response from a wander (issue 27). The design-time claims of the sampled loop (slowest mode,
sampled margins, the discrete certificate) are in tests/test_gs.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from infante_control.guidance.core import (
    MAX_CRAB_RAD,
    CirclePath,
    CrabFilter,
    DepthProfile,
    Guidance,
    GuidanceConfigError,
    LineOfSight,
    SpeedProfile,
)

#: The campaigns' sensor noise (config/campaigns/*.yaml): depth, attitude, rates, velocity.
CAMPAIGN_NOISE = {"depth_m": 0.02, "attitude_rad": 0.001, "rate_rad_s": 0.001, "velocity_mps": 0.01}


def _noisy_circle(controller: str, law: str = "alos", bandwidth: float = 0.2, seed: int = 3) -> dict:
    from infante_control.mpc.autopilot import MpcAutopilot, load_preset
    from infante_control.scheduled.autopilot import GsAutopilot
    from infante_missions.closed_loop import run
    from infante_sim.params import load_parameters
    from infante_sim.simulator import NoiseConfig, Simulator

    params = load_parameters()
    guidance = Guidance(DepthProfile("constant", depth_m=10.0), SpeedProfile(2.0, 2.0),
                        CirclePath(0.0, 100.0, 100.0, True, 20.0), 0.0, LineOfSight(law, 20.0),
                        crab_filter=CrabFilter(bandwidth))
    autopilot = GsAutopilot(params) if controller == "gs" else MpcAutopilot(params, load_preset("tuned"))
    sim = Simulator(params, dt=0.01, initial_depth=10.0, noise=NoiseConfig(**CAMPAIGN_NOISE), seed=seed)
    return run(sim, autopilot, guidance, 500.0)["metrics"]


@pytest.mark.parametrize("controller", ["gs", "mpc"])
def test_the_noisy_circle_is_held_under_five_centimetres(controller):
    """100 m circle at 2 m/s, the campaigns' noise, ALOS with the filtered crab: steady cross-track RMS
    measured 0.0094 m (GS) and 0.0089 m (MPC); with the raw crab (bandwidth 0, the law as it was) the
    GS figure is 0.0500 m, 5.3x (0.0825 m with the bank of the seed's three depth measurements): the
    test sees the error it is meant to catch."""
    filtered = _noisy_circle(controller)["cross_track_rms_steady_m"]
    assert filtered <= 0.05
    if controller == "gs":
        assert _noisy_circle(controller, bandwidth=0.0)["cross_track_rms_steady_m"] > 3.0 * filtered


def test_the_crab_filter_follows_a_ramp_without_lag_and_cuts_the_noise():
    """A crab changing at a constant rate is followed with no steady lag (a first-order low-pass of the
    same bandwidth lags by rate / w: 0.005 rad here); white noise of 0.005 rad comes out at least 3x
    smaller in standard deviation."""
    rng = np.random.default_rng(1)
    rate, dt = 0.001, 0.1  # rad/s, s
    f = CrabFilter(0.2)
    for k in range(2000):
        out = f.update(0.05 + rate * k * dt, 2.0, dt)
    assert out == pytest.approx(0.05 + rate * 1999 * dt, abs=2e-4)
    f = CrabFilter(0.2)
    noisy = [f.update(0.1 + 0.005 * rng.standard_normal(), 2.0, dt) for _ in range(5000)]
    assert np.mean(noisy[1000:]) == pytest.approx(0.1, abs=1e-3)
    assert np.std(noisy[1000:]) < 0.005 / 3


def test_the_crab_filter_is_bounded_and_ignores_what_is_no_crab():
    """Bounded to MAX_CRAB_RAD; a NaN reading or one taken below 0.5 m/s leaves it where it is; the first
    reading starts it; bandwidth 0 passes the bounded reading through; a negative bandwidth is named."""
    f = CrabFilter(0.2)
    assert f.update(math.nan, 2.0, 0.1) is None
    assert f.update(0.1, 0.2, 0.1) is None  # too slow to be a crab
    assert f.update(0.1, 2.0, 0.1) == 0.1
    for _ in range(1000):
        held = f.update(3.0, 2.0, 0.1)
    assert held == pytest.approx(MAX_CRAB_RAD)
    assert f.update(math.inf, 2.0, 0.1) == held and f.update(-0.4, 0.0, 0.1) == held
    assert CrabFilter(0.0).update(0.7, 2.0, 0.1) == MAX_CRAB_RAD
    with pytest.raises(GuidanceConfigError, match="crab_filter_bandwidth_rad_s"):
        CrabFilter(-1.0)


def test_first_peak_overshoot_and_wander_tell_a_step_response_from_a_current():
    """An 8 m step answered with a 3.1 % overshoot that settles, then pushed 0.6 m past the setpoint 40 s
    later (a current): the overshoot criterion counts the push (7.5 %), the first-peak figure does not
    (3.1 %), and the wander says what the push was (0.6 m)."""
    from infante_missions.metrics import run_metrics

    t = np.arange(0.0, 80.0, 0.1)
    ref_t, ref = np.array([0.0, 5.0]), np.array([10.0, 18.0])
    z = np.where(t < 5.0, 10.0, 18.0 - 8.0 * np.exp(-(t - 5.0) / 3.0) * np.cos((t - 5.0) / 4.0))
    z = z + 0.6 * np.exp(-(((t - 50.0) / 4.0) ** 2))
    m = run_metrics({"t": t, "z": z, "theta": np.zeros_like(t)}, {"t": ref_t, "depth_m": ref}, {}, {}, 0.4)
    assert m["depth_overshoot_pct"] == pytest.approx(100 * 0.6 / 8, abs=0.3)
    assert m["depth_overshoot_first_peak_pct"] == pytest.approx(3.13, abs=0.05)
    assert m["depth_wander_m"] == pytest.approx(0.6, abs=0.05)
