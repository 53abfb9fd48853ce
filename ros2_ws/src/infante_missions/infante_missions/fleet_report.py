"""A fleet run's report: the formation's figures, its table, per-vehicle messages; HTML (zoomable) and PNG.

From the run's one bag (every vehicle's namespaced topics, :func:`infante_missions.fleet.fleet_series_from_bag`)
and its :class:`~infante_missions.fleet_stack.FleetResult`. Pure: bags, numpy, plotly and matplotlib, no rclpy.
"""

from __future__ import annotations

import html
import math
from pathlib import Path

from infante_bag.bag_reader import load_series
from infante_missions.fleet import FleetScenario, fleet_metrics
from infante_missions.report import _relative, metrics_json
from infante_missions.report_figures import (
    RUN_COLOURS,
    Figure,
    Level,
    Panel,
    Trace,
    Window,
    figure_html,
    figure_png,
    plotly_script,
)

#: The table's rows: (key, label, format).
FLEET_ROWS = (
    ("converged_s", "converged (coordination error within 1 m from then on) [s]", "{:.1f}"),
    ("coordination_rms_after_m", "coordination error RMS after convergence [m]", "{:.3f}"),
    ("coordination_max_after_m", "coordination error max after convergence [m]", "{:.3f}"),
    ("coordination_final_m", "coordination error at the end [m]", "{:.3f}"),
    ("cross_track_rms_m", "cross-track RMS after convergence (all vehicles) [m]", "{:.3f}"),
    ("vehicles_lost", "vehicles lost", "{:.0f}"),
    ("real_time_factor", "fleet real-time factor", "{:.1f}"),
)


def fleet_figures(fleet: FleetScenario, bag: Path, series: dict, metrics: dict) -> list[Figure]:
    """The formation's figures: tracks, the coordination error, each vehicle's gamma and speed asked, depths."""
    names = [f"/infante_{k + 1}" for k in range(len(fleet.vehicles))]
    colour = {n: RUN_COLOURS[i % len(RUN_COLOURS)] for i, n in enumerate(names)}
    per = {n: load_series(bag, vehicle=n) for n in names}
    t = series["t"]
    track = Panel("north [m]", [])
    for n, s in per.items():
        if s.path_xy_ned is not None and len(s.path_xy_ned):
            track.traces.append(Trace(s.path_xy_ned[:, 1], s.path_xy_ned[:, 0], f"{n} path", colour[n], "dash",
                                      width=1))
        track.traces.append(Trace(s.odometry["y"], s.odometry["x"], n, colour[n]))
    error = metrics["coordination_error_m"]
    coord = Panel("coordination error [m]", [Trace(t, error, "largest |gamma_i - gamma_j|", "#000000")],
                  levels=[Level(1.0, "1 m: converged below it", "#2ca02c")], include_zero=True)
    if math.isfinite(metrics["converged_s"]):
        coord.windows.append(Window(metrics["converged_s"], float(t[-1]), "after convergence"))
    gamma = Panel("gamma [m]", [])
    speed = Panel("speed asked [m/s]", [],
                  levels=[Level(fleet.speed_mps, f"formation speed {fleet.speed_mps:g} m/s", "#555555"),
                          Level(fleet.speed_mps + fleet.coordination.max_correction_mps, "saturation", "#d62728"),
                          Level(fleet.speed_mps - fleet.coordination.max_correction_mps, "saturation", "#d62728")])
    depth = Panel("depth [m] (down)", [], invert=True)
    for k, n in enumerate(names):
        gamma.traces.append(Trace(t, series["gamma"][:, k], n, colour[n]))
        speed.traces.append(Trace(t, series["speed"][:, k], n, colour[n]))
        depth.traces.append(Trace(per[n].odometry["t"], per[n].odometry["z"], n, colour[n]))
    return [
        Figure("fleet_track", "The fleet's tracks (north-east, from above)",
               "Each vehicle's track (solid) on its own path (dashed), in the one map frame.", [track],
               xlabel="east [m]", equal_aspect=True, panel_height_px=560),
        Figure("coordination_error", "Coordination error against time",
               "The largest along-path distance between what the formation asks and what is flown (the spread of "
               "the vehicles' path parameters gamma); the shaded span is the table's 'after convergence'.", [coord]),
        Figure("gamma_speed", "Path parameters and the speeds the consensus asks",
               "Each vehicle's gamma (its virtual target's progress less its place in the formation) and the speed "
               "its coordination node asked of the target: ahead, it slows; behind, it speeds up, within the "
               "saturation.", [gamma, speed]),
        Figure("fleet_depth", "Depths", "Each vehicle's depth (positive down).", [depth]),
    ]


def write_fleet_report(fleet: FleetScenario, result, bag: Path, out_dir: Path) -> dict:
    """``report.html``, ``figures/*.png`` and ``metrics.json`` of a fleet run in ``out_dir``; their paths, the table."""
    from infante_missions.fleet import fleet_series_from_bag

    series = fleet_series_from_bag(fleet, bag)
    metrics = fleet_metrics(series, result.lost)
    metrics["real_time_factor"] = result.real_time_factor
    described = fleet_figures(fleet, bag, series, metrics)
    pngs = [figure_png(f, out_dir / "figures" / f"{f.key}.png") for f in described]
    table_rows = [(label, fmt.format(metrics[key]) if isinstance(metrics.get(key), (int, float)) and math.isfinite(
        metrics[key]) else "-") for key, label, fmt in FLEET_ROWS]
    n = len(fleet.vehicles)
    minutes = max(result.sim_time_s / 60.0, 1e-9)
    messages = [(f"/infante_{k + 1}", result.messages["sent"][k], result.messages["delivered"][k],
                 result.messages["lost"][k], result.messages["sent"][k] / minutes) for k in range(n)]
    text = "\n".join([f"{label:60s} {value:>10s}" for label, value in table_rows] + [
        f"{'vehicle':14s}{'sent':>8s}{'delivered':>11s}{'lost':>8s}{'per min':>9s}"] + [
        f"{v:14s}{s:8d}{d:11d}{lo:8d}{pm:9.2f}" for v, s, d, lo, pm in messages])
    out = {k: v for k, v in metrics.items() if k != "coordination_error_m"}
    out.update(messages=result.messages, lost=result.lost, completed=result.completed, stop_reason=result.stop_reason)
    (out_dir / "metrics.json").write_text(metrics_json(out) + "\n", encoding="utf-8")
    rows = "".join(f"<tr><th>{html.escape(label)}</th><td>{html.escape(value)}</td></tr>"
                   for label, value in table_rows)
    mrows = "".join(f"<tr><th>{html.escape(v)}</th><td>{s}</td><td>{d}</td><td>{lo}</td><td>{pm:.2f}</td></tr>"
                    for v, s, d, lo, pm in messages)
    sections = "".join(
        f'<figure id="{html.escape(f.key)}" class="report-figure">{figure_html(f)}<figcaption><strong>Figure {i}: '
        f'{html.escape(f.title)}.</strong> {html.escape(f.caption)} <a href="{html.escape(_relative(p, out_dir))}">'
        f'PNG</a></figcaption></figure>' for i, (f, p) in enumerate(zip(described, pngs), start=1))
    lost = "".join(f'<p class="warning"><strong>{html.escape(ns)} lost</strong>: {html.escape(why)}</p>'
                   for ns, why in result.lost.items())
    cut = f'<p class="warning">{html.escape(result.stop_reason)}</p>' if result.stop_reason and not result.lost else ""
    link = html.escape(_relative(bag, out_dir))
    c, ch = fleet.coordination, fleet.channel
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>INFANTE fleet: {html.escape(fleet.name)}</title>
<style>body{{font-family:sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;line-height:1.4}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:4px 10px;text-align:right}}th{{text-align:left}}
figure{{margin:2em 0}}figcaption{{font-size:0.95em;color:#333;max-width:60em}}.warning{{color:#a00}}</style>
{plotly_script()}
</head><body>
<h1>INFANTE fleet: {html.escape(fleet.name)}</h1>
<p>{n} vehicles ({', '.join(f'/infante_{k + 1}' for k in range(n))}), controller {html.escape(fleet.controller)},
{fleet.speed_mps:g} m/s at {fleet.depth_m:g} m; graph {html.escape(fleet.graph)}; consensus gain {c.gain_per_s:g} 1/s,
saturation {c.max_correction_mps:g} m/s, {'event-triggered' if c.event_triggered else 'periodic'} sending; channel: a
{ch.frame_s:g} s TDMA frame, {ch.delay_s:g} s delay, {100 * ch.loss:g} % loss. {result.sim_time_s:g} s of sim time.</p>
{lost}{cut}
<h2>The formation</h2><table>{rows}</table>
<h2>Messages per vehicle</h2>
<table><tr><th>vehicle</th><th>sent</th><th>delivered (to each receiver)</th><th>lost (per receiver)</th>
<th>sent per minute</th></tr>{mrows}</table>
<h2>Figures</h2><p>Every figure zooms: drag a box, double-click to reset.</p>
{sections}
<h2>Bag</h2><ul><li><a href="{link}/">{link}</a>: every vehicle's topics (<code>/infante_1/...</code>), one /clock and
one /tf tree under <code>map</code></li></ul>
</body></html>
"""
    report = out_dir / "report.html"
    report.write_text(page, encoding="utf-8")
    return {"report": report, "figures": pngs, "table": text, "metrics": out}
