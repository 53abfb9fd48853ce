"""The report's figures (infante_missions.report_figures): what each draws, on synthetic runs."""

from __future__ import annotations

import math

import numpy as np

from infante_bag.bag_reader import Series
from infante_missions.report import _figure_context
from infante_missions.report_figures import figure_html, report_figures, thin, wrapped_deg


def _run(psi_offset: float = 0.0, heading_rep_shift: bool = False, nav: bool = False) -> Series:
    """A 200 s circle at 10 Hz: heading turning through +/-pi, a depth step at 50 s, a path of one lap."""
    t = np.arange(0.0, 200.0, 0.1)
    psi_setpoint = np.angle(np.exp(1j * 0.05 * t))
    psi = psi_setpoint + psi_offset
    if heading_rep_shift:  # the same angle in [-pi/2, 3pi/2] (what broke the Foxglove panel)
        psi = np.where(np.angle(np.exp(1j * psi)) < -math.pi / 2, np.angle(np.exp(1j * psi)) + 2 * math.pi,
                       np.angle(np.exp(1j * psi)))
    z = np.where(t < 50.0, 5.0, 10.0 - 5.0 * np.exp(-(t - 50.0) / 5.0))
    odometry = {"t": t, "x": 100 * np.sin(0.05 * t), "y": 100 - 100 * np.cos(0.05 * t), "z": z,
                "theta": np.where((t > 50) & (t < 60), -0.2, 0.0), "psi": psi, "u": np.full_like(t, 2.0)}
    setpoint = {"t": t, "depth_m": np.where(t < 50.0, 5.0, 10.0), "heading_rad": psi_setpoint,
                "surge_speed_mps": np.full_like(t, 2.0), "cross_track_error_m": 0.01 * np.sin(t),
                "along_track_m": 4.0 * t, "pitch_rad": np.zeros_like(t)}
    fins = {"t": t, "bow": 0.1 * np.sin(t), "stern": 0.05 * np.cos(t), "rudder": np.full_like(t, -0.08),
            "thrust": np.zeros_like(t)}
    angles = np.linspace(0, 2 * math.pi, 73)
    path = np.column_stack([100 * np.sin(angles), 100 - 100 * np.cos(angles), np.zeros_like(angles)])
    s = Series(odometry=odometry, setpoint=setpoint, command=dict(fins), actuators=dict(fins), path_xy_ned=path)
    if nav:
        s.ground_truth = dict(odometry)
        s.odometry = dict(odometry, x=odometry["x"] + 0.5, z=odometry["z"] - 0.02, psi=odometry["psi"] + 0.003)
        pose = np.tile(np.diag([0.25, 0.25, 0.0004, 1e-5])[None], (len(t), 1, 1))
        s.estimate_covariance = {"t": t, "pose": pose, "twist": np.tile(np.eye(3)[None] * 0.01, (len(t), 1, 1))}
    return s


def _by_key(figures):
    return {f.key: f for f in figures}


def test_the_pitch_panel_names_the_mpc_presets_own_soft_limit():
    series = {"mpc": _run(), "gs": _run()}
    for preset, limit in (("tuned", 0.18), ("seed", 0.2)):
        fig = _by_key(report_figures(series, 0.4363, _figure_context(series, None, preset)))["pitch"]
        levels = sorted(level.y for level in fig.panels[0].levels)
        assert levels == [-limit, limit] and preset in fig.panels[0].levels[0].name
        assert "no pitch constraint" in fig.caption and "0.200 rad, past the MPC limit" in fig.caption \
            if preset == "tuned" else "0.200 rad" in fig.caption
    gs_only = _by_key(report_figures({"gs": _run()}, 0.4363, _figure_context({"gs": _run()}, None, None)))
    assert not gs_only["pitch"].panels[0].levels  # no MPC flown: no MPC limit drawn


def test_heading_and_its_setpoint_are_drawn_wrapped_the_same_way_and_their_difference_wrapped():
    series = {"mpc": _run(psi_offset=0.01, heading_rep_shift=True)}
    fig = _by_key(report_figures(series, 0.4363, _figure_context(series)))["heading"]
    setpoint, measured = fig.panels[0].traces
    for trace in (setpoint, measured):
        finite = trace.y[np.isfinite(trace.y)]
        assert finite.min() > -180.0 and finite.max() <= 180.0
    # measured within a degree of the setpoint wherever both are drawn (never 360 deg apart)
    both = np.interp(measured.x, setpoint.x[np.isfinite(setpoint.y)], setpoint.y[np.isfinite(setpoint.y)])
    apart = np.abs(measured.y - both)
    apart = apart[np.isfinite(apart)]
    assert np.mean(apart < 1.0) > 0.97  # (the interpolation across a wrap is the rest)
    error = fig.panels[1].traces[0].y
    assert np.allclose(error, math.degrees(0.01), atol=1e-3)
    assert np.isnan(measured.y).sum() >= 1  # a gap at each wrap: no line across the plot


def test_the_cross_track_window_starts_where_the_first_lap_ends():
    series = {"mpc": _run(), "gs": _run()}
    context = _figure_context(series)
    lap = 2 * math.pi * 100 * math.sin(math.radians(2.5)) / math.radians(2.5)  # the 73-point polygon's length
    start = context["steady_from_s"]["mpc"]
    assert abs(start - lap / 4.0) < 0.15  # along_track = 4 t
    fig = _by_key(report_figures(series, 0.4363, context))["cross_track"]
    (window,) = fig.panels[0].windows  # both runs' windows start together: one shaded span
    assert window.x0 == start and window.x1 == series["mpc"].setpoint["t"][-1]


def test_a_two_controller_report_draws_commanded_and_measured_fins_with_their_limits():
    fig = _by_key(report_figures({"mpc": _run(), "gs": _run()}, 0.4363))["fins"]
    for panel in fig.panels:
        names = [t.name for t in panel.traces]
        assert names == ["mpc commanded", "mpc measured", "gs commanded", "gs measured"]
        assert sorted(level.y for level in panel.levels) == [-0.4363, 0.4363]
        assert panel.traces[0].step and not panel.traces[1].step


def test_the_navigation_figure_shows_zero_on_every_axis_and_the_three_sigma_bounds():
    series = {"mpc": _run(nav=True)}
    fig = _by_key(report_figures(series, 0.4363))["navigation"]
    assert all(panel.include_zero for panel in fig.panels)
    horizontal, depth, heading = fig.panels
    assert np.allclose(horizontal.traces[0].y, 0.5) and np.allclose(horizontal.traces[1].y, 3.0 * math.sqrt(0.5))
    assert np.allclose(depth.traces[0].y, -0.02) and np.allclose(depth.traces[1].y, 0.06)
    assert np.allclose(heading.traces[0].y, math.degrees(0.003), atol=1e-6)
    html = figure_html(fig)
    assert html.replace(" ", "").count('"rangemode":"tozero"') == 3


def test_thinning_keeps_every_peak_and_gap():
    x = np.arange(60_001) * 0.01
    y = np.sin(x)
    y[12_345], y[40_000] = 3.0, -4.0
    y[30_000] = np.nan
    tx, ty = thin(x, y)
    assert len(tx) <= 4000 and np.all(np.diff(tx) > 0)
    assert ty[np.isfinite(ty)].max() == 3.0 and ty[np.isfinite(ty)].min() == -4.0
    assert np.isnan(ty).sum() == 1 and tx[-1] == x[-1] and tx[0] == x[0]
    assert np.isnan(wrapped_deg([0.0, 1.0], np.array([3.1, -3.1]))[1]).sum() == 1
