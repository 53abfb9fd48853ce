"""Metrics on synthetic responses whose figures are known."""

from __future__ import annotations

import math

import numpy as np
import pytest

from infante_missions.metrics import hold, run_metrics, step_metrics


def test_first_order_step_figures():
    t = np.arange(0, 100, 0.01)
    ref_t = np.array([0.0, 10.0])
    ref = np.array([10.0, 18.0])
    tau = 4.0
    z = np.where(t < 10, 10.0, 18.0 - 8.0 * np.exp(-(t - 10) / tau))
    (s,) = step_metrics(t, z, ref_t, ref)
    assert s.overshoot_pct == pytest.approx(0.0, abs=1e-9)
    assert s.rise_time_s == pytest.approx(tau * math.log(9), abs=0.02)  # 10 % -> 90 %
    assert s.settling_time_s == pytest.approx(tau * math.log(50), abs=0.02)  # 2 % band
    assert s.steady_state_error_m < 1e-6


def test_overshoot_of_an_underdamped_response():
    t = np.arange(0, 200, 0.01)
    zeta, wn = 0.5, 0.5
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t))
    z = np.concatenate([[0.0], 8.0 * y[:-1]])
    (s,) = step_metrics(t, z, np.array([0.0, 0.005]), np.array([0.0, 8.0]))
    assert s.overshoot_pct == pytest.approx(100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=0.01)


def test_hold_and_run_metrics_keys_and_saturation():
    t = np.arange(0, 50, 0.1)
    odo = {"t": t, "z": np.full_like(t, 5.0), "theta": np.full_like(t, 0.1)}
    sp = {"t": t, "depth_m": np.full_like(t, 5.5), "cross_track_error_m": np.full_like(t, 2.0)}
    act = {"t": t, "bow": np.where(t > 25, 0.4363, 0.0), "stern": np.zeros_like(t), "rudder": np.zeros_like(t)}
    m = run_metrics(odo, sp, act, act, fin_limit=0.4363)
    assert m["depth_iae_m_s"] == pytest.approx(0.5 * 49.9)
    assert m["cross_track_rms_m"] == pytest.approx(2.0)
    assert m["bow_saturation_time_s"] == pytest.approx(24.9, abs=0.11)
    assert m["pitch_max_abs_rad"] == pytest.approx(0.1)
    assert np.array_equal(hold(np.array([-1.0, 0.05, 0.1]), np.array([0.0, 0.1]), np.array([1.0, 2.0])),
                          np.array([1.0, 1.0, 2.0]))
