"""Mission report: metrics side by side and comparison figures.

HTML (figures embedded) and PNG; pure: bags, numpy, matplotlib, no rclpy.
"""

from __future__ import annotations

import dataclasses
import html
import json
import math
import os
from pathlib import Path

import numpy as np

from infante_bag.bag_reader import load_series
from infante_missions.metrics import first_lap_length, run_metrics

#: The rows of the comparison table: (key, label, format).
TABLE_ROWS = (
    ("depth_overshoot_pct", "depth overshoot [%]", "{:.2f}"),
    ("depth_overshoot_m", "depth overshoot [m]", "{:.3f}"),
    ("rise_time_s", "rise time 10-90 % [s]", "{:.1f}"),
    ("settling_time_s", "settling time 2 % [s]", "{:.1f}"),
    ("steady_state_error_m", "steady-state error [m]", "{:.3f}"),
    ("depth_iae_m_s", "depth IAE [m s]", "{:.1f}"),
    ("pitch_max_abs_rad", "max |pitch| [rad]", "{:.3f}"),
    ("turning_diameter_m", "turning circle diameter [m]", "{:.1f}"),
    ("cross_track_rms_m", "cross-track RMS [m]", "{:.2f}"),
    ("cross_track_max_m", "cross-track max [m]", "{:.2f}"),
    ("cross_track_rms_steady_m", "cross-track RMS after the first lap/leg [m]", "{:.3f}"),
    ("cross_track_max_legs_m", "cross-track max, straight legs after 30 s [m]", "{:.3f}"),
    ("turn_overshoot_max_m", "overshoot past a new leg after a turn [m]", "{:.2f}"),
    ("bow_rms_rad", "bow plane RMS [rad]", "{:.3f}"),
    ("stern_rms_rad", "stern plane RMS [rad]", "{:.3f}"),
    ("rudder_rms_rad", "rudder RMS [rad]", "{:.3f}"),
    ("bow_saturation_time_s", "bow plane saturated [s]", "{:.1f}"),
    ("stern_saturation_time_s", "stern plane saturated [s]", "{:.1f}"),
    ("solve_time_us_p50", "controller step p50 [us]", "{:.0f}"),
    ("solve_time_us_p99", "controller step p99 [us]", "{:.0f}"),
    ("late_steps", "controller steps on a stale sample", "{:.0f}"),
    ("real_time_factor", "stack real-time factor", "{:.1f}"),
    ("health_commands_missed", "commands missed (lockstep instants stepped without one)", "{:.0f}"),
    ("health_commands_dropped", "commands dropped for their stamp during the run", "{:.0f}"),
    ("health_safe_command_s", "safe command flown [s]", "{:.2f}"),
    ("health_controller_safe_commands", "controller safe commands", "{:.0f}"),
    ("health_samples_refused_ahead", "controller samples refused as ahead of its clock", "{:.0f}"),
    ("drift_final_pct", "navigation: drift at the end [% of distance]", "{:.3f}"),
    ("drift_max_pct", "navigation: largest drift [% of distance]", "{:.3f}"),
    ("horizontal_error_max_m", "navigation: largest horizontal error [m]", "{:.2f}"),
    ("depth_error_rms_m", "navigation: depth error RMS [m]", "{:.4f}"),
    ("heading_error_rms_deg", "navigation: heading error RMS [deg]", "{:.3f}"),
    ("nees_in_band_fraction", "navigation: NEES inside its 95 % band", "{:.3f}"),
    ("outside_3sigma_fraction", "navigation: samples outside 3 sigma", "{:.4f}"),
    ("horizontal_error_after_fix_m", "navigation: error 5 s after the first GNSS fix [m]", "{:.2f}"),
)


def json_ready(value):
    """Plain JSON values: NaN and infinities become None (null), numpy scalars floats, paths strings."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (bool, str, type(None))):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return str(value)


def metrics_json(metrics: dict) -> str:
    """Metrics as strict JSON (no bare NaN: an undefined figure is null).

    Examples
    --------
    >>> print(metrics_json({"overshoot_m": float("nan"), "steps": 2}))
    {
      "overshoot_m": null,
      "steps": 2
    }
    """
    return json.dumps(json_ready(metrics), indent=2, allow_nan=False)


def bag_metrics(bag: Path, fin_limit: float, path=None, raw: dict | None = None) -> tuple[dict, object]:
    """A bag's metrics (see :func:`infante_missions.metrics.run_metrics`) and its series.

    The first lap or leg (for the steady cross-track figures) is that of the recorded ``/infante/path``.

    A run flown on the estimate (the bag has the ground truth): the vehicle's metrics are the
    truth's, the cross-track the true one (against ``path``, the scenario's path object, exactly;
    without it the distance to the recorded ``/infante/path`` polyline, whose arcs are chords
    every 5 deg: a few cm), and the navigation's figures are added
    (:func:`infante_nav.consistency.navigation_metrics`, the NEES from the messages' covariances).

    Adds, from the controller status: step-time percentiles [us], steps not in ``tracking``,
    the largest soft-constraint slack and the controller's rejected-input count.
    """
    series = load_series(bag, raw)  # raw: the recorder's in-memory copy of the bag's series, when it kept one
    points = series.path_xy_ned
    length = first_lap_length(points) if points is not None and len(points) > 1 else None
    vehicle, setpoint, navigation = series.odometry, series.setpoint, {}
    if len(series.ground_truth.get("t", [])):
        vehicle = series.ground_truth
        setpoint = dict(setpoint, cross_track_error_m=_true_cross_track(series, path))
        navigation = bag_navigation_metrics(series)
    m = run_metrics(vehicle, setpoint, series.actuators, series.command, fin_limit, path_length_m=length)
    m.update(navigation)
    if len(series.status.get("t", [])):
        m["solve_time_us_p50"] = float(np.percentile(series.status["solve_time_us"], 50))
        m["solve_time_us_p99"] = float(np.percentile(series.status["solve_time_us"], 99))
        modes = list(series.status["mode"])
        m["fallback_steps"] = sum(1 for x in modes if x != "tracking")
        m["max_slack"] = float(np.max(series.status["max_slack"]))
        m["rejected_inputs"] = int(np.max(series.status["rejected_inputs"]))
        m["late_steps"] = int(np.max(series.status["late_steps"]))
        m["input_age_s_max"] = float(np.max(series.status["input_age_s"]))
    m["message_counts"] = series.counts
    return m, series


def _true_cross_track(series, path) -> np.ndarray:
    """The true position's cross-track error at the setpoint instants (see :func:`bag_metrics`)."""
    from infante_missions.closed_loop import true_cross_track

    sp, truth = series.setpoint, series.ground_truth
    north = np.interp(sp["t"], truth["t"], truth["x"])
    east = np.interp(sp["t"], truth["t"], truth["y"])
    if path is not None:
        return np.array([true_cross_track(path, leg, n, e) for leg, n, e in zip(sp["path_leg"], north, east)])
    points = series.path_xy_ned
    if points is None or len(points) < 2:
        return np.full(len(north), np.nan)
    a, b = np.asarray(points[:-1])[:, :2], np.asarray(points[1:])[:, :2]
    ab = b - a
    p = np.column_stack([north, east])[:, None, :]
    s = np.clip(np.einsum("nki,ki->nk", p - a, ab) / np.maximum(np.einsum("ki,ki->k", ab, ab), 1e-12), 0.0, 1.0)
    return np.min(np.linalg.norm(p - (a + s[..., None] * ab), axis=2), axis=1)


def bag_navigation_metrics(series, every_s: float = 0.1) -> dict:
    """The navigation figures of a bag flown on the estimate, every ``every_s`` of sim time.

    The NEES takes the covariance nav_msgs/Odometry carries: the pose's (position, heading) and
    the twist's (velocity) blocks, without the cross terms between them (a message has none).
    """
    from infante_nav.consistency import navigation_metrics

    est, truth, cov = series.odometry, series.ground_truth, series.estimate_covariance
    if not len(cov.get("t", [])):
        return {}
    grid = np.arange(max(est["t"][0], truth["t"][0]), min(est["t"][-1], truth["t"][-1]) + 1e-9, every_s)
    ie = np.clip(np.searchsorted(est["t"], grid - 1e-6), 0, len(est["t"]) - 1)
    it = np.clip(np.searchsorted(truth["t"], grid - 1e-6), 0, len(truth["t"]) - 1)
    ic = np.clip(np.searchsorted(cov["t"], grid - 1e-6), 0, len(cov["t"]) - 1)
    error = np.column_stack([est[k][ie] - truth[k][it] for k in ("x", "y", "z", "u", "v", "w", "psi")])
    error[:, 6] = np.angle(np.exp(1j * error[:, 6]))
    P = np.zeros((len(grid), 7, 7))
    pose, twist = cov["pose"][ic], cov["twist"][ic]
    order = [0, 1, 2, 6]  # the pose block's N, E, D, heading in the 7-state order
    P[:, np.ix_(order, order)[0], np.ix_(order, order)[1]] = pose
    P[:, 3:6, 3:6] = twist
    nees = np.einsum("ni,ni->n", error, np.linalg.solve(P, error[..., None])[..., 0])
    estimate = {"t": grid, "x": est["x"][ie], "y": est["y"][ie], "z": est["z"][ie], "psi": est["psi"][ie],
                "nees": nees, "sigma_x": np.sqrt(pose[:, 0, 0]), "sigma_y": np.sqrt(pose[:, 1, 1])}
    return navigation_metrics({"x": truth["x"][it], "y": truth["y"][it], "z": truth["z"][it],
                               "psi": truth["psi"][it]}, estimate)


def format_table(metrics: dict[str, dict]) -> str:
    """A plain-text table, one column per controller."""
    names = list(metrics)
    lines = [f"{'metric':30s}" + "".join(f"{n:>14s}" for n in names)]
    for key, label, fmt in TABLE_ROWS:
        if not any(key in metrics[n] for n in names):
            continue
        cells = []
        for n in names:
            v = metrics[n].get(key)
            cells.append(f"{'-' if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v):>14s}")
        lines.append(f"{label:30s}" + "".join(cells))
    return "\n".join(lines)


def comparison_figures(series: dict[str, object], out_dir: Path, fin_limit: float, title: str,
                       prefix: str = "compare_", context: dict | None = None) -> list[Path]:
    """The report's figures (:func:`infante_missions.report_figures.report_figures`) as PNG files, 150 dpi.

    ``title`` heads each figure; ``context`` is :func:`report_figures`'s (the MPC's pitch limit, the
    steady windows, the cross-track to draw). A run flown on the estimate is drawn as it truly went.
    """
    from infante_missions.report_figures import figure_png, report_figures

    files = []
    for fig in report_figures(series, fin_limit, context or _figure_context(series)):
        fig = dataclasses.replace(fig, title=f"{title}: {fig.title}")
        files.append(figure_png(fig, out_dir / f"{prefix}{fig.key}.png"))
    return files


def _figure_context(series: dict, path=None, mpc_preset: str | None = None) -> dict:
    """What the figures draw beside the signals: the MPC's soft pitch limit, the cross-track and its steady window."""
    context: dict = {}
    if mpc_preset is not None:
        from infante_control.mpc.autopilot import load_preset

        context["pitch_limit_rad"] = float(load_preset(mpc_preset).vertical.soft_limits[0])
        context["mpc_preset"] = mpc_preset
    cross, steady = {}, {}
    for name, s in series.items():
        sp = s.setpoint
        if not len(sp.get("t", [])) or not np.isfinite(np.asarray(sp["cross_track_error_m"], dtype=float)).any():
            continue
        e = _true_cross_track(s, path) if len(s.ground_truth.get("t", [])) else sp["cross_track_error_m"]
        cross[name] = (sp["t"], e)
        points = s.path_xy_ned
        length = first_lap_length(points) if points is not None and len(points) > 1 else None
        if length:
            after = np.flatnonzero(np.abs(sp["along_track_m"]) >= length)
            if len(after):
                steady[name] = float(sp["t"][after[0]])
    context["cross_track"], context["steady_from_s"] = cross, steady
    return context


def write_report(scenario, runs: dict[str, dict], out_dir: Path, fin_limit: float,
                 compare_guidance_laws: bool = False) -> dict:
    """runs: controller -> {"bag": Path, "real_time_factor": float, ...}. Returns the paths written.

    On a scenario with a path, ``compare_guidance_laws`` adds the LOS / ILOS / ALOS comparison
    (:func:`compare_laws`) to the report and to ``guidance_laws.json``.
    """
    metrics, series = {}, {}
    path = None
    if getattr(scenario, "navigation", "truth") == "estimated":
        from infante_control.guidance.core import build_guidance

        path = build_guidance(scenario.guidance).path
    for name, run in runs.items():
        m, s = bag_metrics(Path(run["bag"]), fin_limit, path, run.get("raw"))
        m["real_time_factor"] = run.get("real_time_factor", math.nan)
        if run.get("sim_time_s") is None and run.get("wall_time_s") and len(s.odometry["t"]):
            # a process-per-node run knows its wall time, not how far the sim got: the bag does
            m["real_time_factor"] = float(s.odometry["t"][-1]) / float(run["wall_time_s"])
        m["completed"] = bool(run.get("completed", True))
        m["stop_reason"] = str(run.get("stop_reason", ""))
        health = run.get("health")
        if health is not None:  # what the nodes counted about the run (infante_missions.verdict)
            m.update({f"health_{key}": value for key, value in health.as_dict().items()})
            m["health_degraded"] = "; ".join(health.degraded_reasons)
        metrics[name], series[name] = m, s
    from infante_missions.report_figures import figure_html, figure_png, plotly_script, report_figures

    preset = scenario.mpc.get("preset", "tuned") if "mpc" in runs else None
    context = _figure_context(series, path, preset)
    described = report_figures(series, fin_limit, context)
    figures = [figure_png(dataclasses.replace(f, title=f"{scenario.name}: {f.title}"),
                          out_dir / "figures" / f"compare_{f.key}.png") for f in described]
    table = format_table(metrics)
    laws = compare_laws(scenario, list(runs)) if compare_guidance_laws else {}
    if laws:
        (out_dir / "guidance_laws.json").write_text(metrics_json(laws) + "\n", encoding="utf-8")
    (out_dir / "metrics.json").write_text(metrics_json(metrics) + "\n",
                                          encoding="utf-8")
    rows = []
    for key, label, fmt in TABLE_ROWS:
        if not any(key in metrics[n] for n in metrics):
            continue
        cells = "".join(f"<td>{html.escape(_fmt(metrics[n].get(key), fmt))}</td>" for n in metrics)
        rows.append(f"<tr><th>{html.escape(label)}</th>{cells}</tr>")
    sections = "".join(
        f'<figure id="{html.escape(f.key)}" class="report-figure">{figure_html(f)}'
        f'<figcaption><strong>Figure {i}: {html.escape(f.title)}.</strong> {html.escape(f.caption)} '
        f'<a href="{html.escape(_relative(png, out_dir))}">PNG</a></figcaption></figure>'
        for i, (f, png) in enumerate(zip(described, figures), start=1))
    bag_links = {n: html.escape(_relative(Path(r["bag"]), out_dir)) for n, r in runs.items()}
    bags = "".join(f'<li>{html.escape(n)}: <a href="{link}/">{link}</a> (open the folder in Foxglove, PlotJuggler '
                   f'or <code>ros2 bag info</code>)</li>' for n, link in bag_links.items())
    cut_short = "".join(f'<p class="warning"><strong>{html.escape(n)}: cut short</strong>: '
                        f'{html.escape(str(r.get("stop_reason", "")))}. Its metrics cover only what ran.</p>'
                        for n, r in runs.items() if not r.get("completed", True))
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>INFANTE mission: {html.escape(scenario.name)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>body{{font-family:sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;line-height:1.4}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:4px 10px;text-align:right}}th{{text-align:left}}
figure{{margin:2em 0}}figcaption{{font-size:0.95em;color:#333;max-width:60em}}.warning{{color:#a00}}
dl.run{{display:grid;grid-template-columns:max-content auto;gap:2px 1em}}dl.run dt{{font-weight:bold}}
dl.run dd{{margin:0}}</style>
{plotly_script()}
</head><body>
<h1>INFANTE mission: {html.escape(scenario.name)}</h1>
<p>{html.escape(scenario.description)}</p>
<dl class="run">{_run_facts(scenario, runs)}</dl>
{cut_short}
<h2>Metrics</h2>
<table><tr><th>metric</th>{''.join(f'<th>{html.escape(n)}</th>' for n in metrics)}</tr>{''.join(rows)}</table>
{laws_html(laws, scenario)}
<h2>Figures</h2>
<p>Every figure zooms: drag a box on it (a step, a turn, the steady window), double-click to reset; the legend
toggles a curve. Each has a PNG beside it.</p>
{sections}
<h2>Bags</h2><ul>{bags}</ul>
</body></html>
"""
    report = out_dir / "report.html"
    report.write_text(page, encoding="utf-8")
    return {"report": report, "figures": figures, "table": table, "metrics": metrics}


#: The figures the law comparison keeps, with their labels.
LAW_FIGURES = (("cross_track_rms_steady_m", "cross-track RMS after the first lap/leg [m]", "{:.4f}"),
               ("cross_track_max_steady_m", "cross-track max after the first lap/leg [m]", "{:.4f}"),
               ("cross_track_max_legs_m", "cross-track max, straight legs after 30 s [m]", "{:.3f}"),
               ("turn_overshoot_max_m", "overshoot past a new leg after a turn [m]", "{:.2f}"),
               ("rudder_rms_rad", "rudder RMS [rad]", "{:.3f}"))


def compare_laws(scenario, controllers: list[str]) -> dict:
    """The scenario flown with each guidance law (LOS, ILOS, ALOS, the Lyapunov follower) by each controller.

    The same closed loop as the ROS stack's lockstep run, without the middleware (so a few
    seconds per run); the scenario's own law is the one its bags fly. {} without a path.
    Returns {controller: {law: {figure: value}}}.
    """
    from infante_control.guidance.core import GUIDANCE_LAWS
    from infante_missions.campaign import run_scenario_core
    from infante_sim.simulator import SimulationDiverged

    if scenario.guidance.get("path", "none") == "none":
        return {}
    out: dict = {}
    for controller in controllers:
        if controller not in ("mpc", "gs"):
            continue
        for law in GUIDANCE_LAWS:
            variant = dataclasses.replace(scenario, guidance=dict(scenario.guidance, guidance_law=law))
            try:
                m = run_scenario_core(variant, controller)["metrics"]
            except (SimulationDiverged, ValueError) as exc:
                m = {"diverged": str(exc)}
            out.setdefault(controller, {})[law] = {k: m.get(k) for k, _, _ in LAW_FIGURES} | (
                {"diverged": m["diverged"]} if "diverged" in m else {})
    return out


def laws_html(laws: dict, scenario) -> str:
    """The comparison of the guidance laws as an HTML section ('' when there is none)."""
    if not laws:
        return ""
    own = scenario.guidance.get("guidance_law", "")
    head = "".join(f"<th>{html.escape(c)} {html.escape(law)}{' (flown)' if law == own else ''}</th>"
                   for c, by_law in laws.items() for law in by_law)
    rows = []
    for key, label, fmt in LAW_FIGURES:
        cells = "".join(f"<td>{html.escape(_fmt(v.get(key), fmt))}</td>" for by_law in laws.values()
                        for v in by_law.values())
        rows.append(f"<tr><th>{html.escape(label)}</th>{cells}</tr>")
    return (f"<h2>Guidance laws compared</h2><p>The scenario flown with plain LOS, integral LOS (Lekkas and "
            f"Fossen 2014) and adaptive LOS (Fossen, Pettersen and Galeazzi 2015), each with the crab "
            f"compensated, and the seed's Lyapunov/backstepping path follower with a virtual target, surge "
            f"control and adaptation ('lyapunov': it commands the rudder and the thrust, the controller keeps the "
            f"planes), on the pure core (the same loop as the lockstep ROS run, without the middleware). "
            f"The bags fly '{html.escape(own)}'.</p><table><tr><th>figure</th>{head}</tr>{''.join(rows)}</table>")


def _relative(target: Path, base: Path) -> str:
    """``target`` relative to ``base`` (a link that still works when the run's folder is moved), POSIX-style."""
    return Path(os.path.relpath(Path(target).resolve(), Path(base).resolve())).as_posix()


def _run_facts(scenario, runs: dict) -> str:
    """What was flown, as <dt>/<dd> pairs: duration, controllers, the MPC preset, guidance law, navigation."""
    facts = [("duration", f"{scenario.duration_s:g} s of sim time"), ("controllers", ", ".join(runs))]
    if "mpc" in runs:
        from infante_control.mpc.autopilot import load_preset

        preset = load_preset(scenario.mpc.get("preset", "tuned"))
        facts.append(("MPC preset", f"{preset.name}: {preset.description}"))
    if scenario.guidance.get("path", "none") != "none":
        from infante_control.guidance.core import GuidanceSettings

        law = GuidanceSettings.from_mapping(scenario.guidance).guidance_law
        facts.append(("guidance", f"path '{scenario.guidance.get('path')}', law '{law}'"))
    facts.append(("navigation", "the estimate (the filter's odometry; figures show the truth)"
                  if getattr(scenario, "navigation", "truth") == "estimated" else "the simulator's truth"))
    return "".join(f"<dt>{html.escape(k)}</dt><dd>{html.escape(v)}</dd>" for k, v in facts)


def _fmt(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return fmt.format(value)
