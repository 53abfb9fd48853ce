"""The MPC autopilot's depth reference model (pure core)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from infante_control.common.depth_reference import DepthReferenceModel, DepthReferenceSettings

TS = 0.1


def profile(target_of_step, steps, settings=None, start=10.0, speed=2.0):
    model = DepthReferenceModel(settings or DepthReferenceSettings(), TS)
    out = [model.step(target_of_step(k), start, speed) for k in range(steps)]
    return np.array(out), model


def test_a_step_becomes_a_trapezoid_that_lands_on_the_setpoint_without_overshoot():
    s = DepthReferenceSettings(max_rate_per_speed=0.225, max_accel_mps2=0.1)
    depth_rate, _ = profile(lambda k: 18.0, 400, s)
    depth, rate = depth_rate[:, 0], depth_rate[:, 1]
    assert depth.max() == 18.0 and depth[-1] == 18.0 and rate[-1] == 0.0
    assert np.all(np.diff(depth) >= 0.0)  # monotone: no overshoot, no chatter
    assert rate.max() == pytest.approx(0.45)  # 0.225 * 2 m/s
    # acceleration within the limit, except the one sample where it lands (rate to 0 from less
    # than two limit steps)
    accel = np.abs(np.diff(rate)) / TS
    assert np.sum(accel > 0.1 + 1e-9) <= 1 and accel.max() <= 0.2
    first = int(np.argmax(depth >= 18.0))
    # 8 m at 0.45 m/s plus the ramps: 8 / 0.45 + 0.45 / 0.1 = 22.3 s
    assert first * TS == pytest.approx(8.0 / 0.45 + 0.45 / 0.1, abs=0.5)


def test_it_follows_a_reversed_setpoint_and_rises_as_fast_as_it_dives():
    depth_rate, _ = profile(lambda k: 18.0 if k < 300 else 10.0, 700)
    depth = depth_rate[:, 0]
    assert depth[299] == 18.0 and depth[-1] == 10.0
    assert depth[300:].min() == 10.0  # no undershoot on the way up
    assert depth_rate[:, 1].min() == pytest.approx(-0.45)


def test_rate_limit_scales_with_speed_and_never_vanishes():
    s = DepthReferenceSettings(max_rate_per_speed=0.2, min_speed_mps=0.5)
    fast, _ = profile(lambda k: 100.0, 400, s, speed=2.5)
    stopped, _ = profile(lambda k: 100.0, 400, s, speed=0.0)
    assert fast[:, 1].max() == pytest.approx(0.5)
    assert stopped[:, 1].max() == pytest.approx(0.1)


def test_dive_pitch_is_nose_down_when_diving_and_capped():
    s = DepthReferenceSettings(max_rate_per_speed=0.225, max_dive_pitch_rad=0.15)
    model = DepthReferenceModel(s, TS)
    for _ in range(100):
        model.step(50.0, 10.0, 2.0)
    assert model.rate_mps == pytest.approx(0.45)
    assert model.dive_pitch_rad(2.0) == pytest.approx(-0.15)  # asin(0.225) = 0.227, capped
    model.rate_mps = -0.1  # rising
    assert model.dive_pitch_rad(2.0) == pytest.approx(math.asin(0.05))
    model.rate_mps = 0.0
    assert model.dive_pitch_rad(2.0) == 0.0


def test_reset_starts_again_at_the_measured_depth_and_shift_keeps_the_rate():
    model = DepthReferenceModel(DepthReferenceSettings(), TS)
    for _ in range(50):
        model.step(30.0, 10.0, 2.0)
    rate = model.rate_mps
    model.shift(12.0)
    assert model.depth_m == 12.0 and model.rate_mps == rate
    model.reset()
    depth, rate = model.step(30.0, 25.0, 2.0)
    assert depth == pytest.approx(25.0, abs=0.01) and rate == pytest.approx(0.01)


@pytest.mark.parametrize("field, value", [("max_rate_per_speed", 0.0), ("max_accel_mps2", math.nan),
                                          ("max_dive_pitch_rad", 2.0), ("min_speed_mps", -1.0)])
def test_bad_settings_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        DepthReferenceSettings(**{field: value})
    with pytest.raises(ValueError, match="sample_time_s"):
        DepthReferenceModel(DepthReferenceSettings(), 0.0)
