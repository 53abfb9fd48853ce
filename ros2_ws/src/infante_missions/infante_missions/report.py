"""Mission report: metrics side by side and comparison figures.

HTML (figures embedded) and PNG; pure: bags, numpy, matplotlib, no rclpy.
"""

from __future__ import annotations

import base64
import dataclasses
import html
import json
import math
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
                       prefix: str = "compare_") -> list[Path]:
    """Depth/pitch/speed, fins against their limits, and the XY track of one or more runs (PNG).

    With a single run, its commanded fins and speed setpoint are drawn as well. A run flown on the
    estimate is drawn as it truly went (its ground truth), with a figure of the estimate's error.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    first = next(iter(series.values()))
    if len(first.setpoint["t"]):
        axes[0].step(first.setpoint["t"], first.setpoint["depth_m"], where="post", color="k", linestyle="--",
                     label="setpoint")
    for name, s in series.items():
        axes[0].plot(_vehicle(s)["t"], _vehicle(s)["z"], label=name)
        axes[1].plot(_vehicle(s)["t"], _vehicle(s)["theta"], label=name)
        axes[2].plot(_vehicle(s)["t"], _vehicle(s)["u"], label=name)
    single = len(series) == 1
    if single and len(first.setpoint["t"]):
        axes[2].step(first.setpoint["t"], first.setpoint["surge_speed_mps"], where="post", color="k",
                     linestyle="--", label="setpoint")
    axes[0].invert_yaxis()
    axes[0].set_ylabel("depth [m] (down)")
    axes[1].set_ylabel("pitch [rad]")
    axes[1].axhline(0.2, color="gray", linestyle=":", linewidth=1)
    axes[1].axhline(-0.2, color="gray", linestyle=":", linewidth=1)
    axes[2].set_ylabel("surge speed u [m/s]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        _legend_beside(ax)
        ax.grid(alpha=0.3)
    fig.suptitle(f"{title}: depth, pitch, speed")
    fig.tight_layout()
    files.append(out_dir / f"{prefix}depth_pitch_speed.png")
    fig.savefig(files[-1], dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for ax, fin in zip(axes, ("bow", "stern", "rudder")):
        for name, s in series.items():
            if len(s.actuators["t"]):
                ax.plot(s.actuators["t"], s.actuators[fin], label=f"{name} (actual)" if single else name)
            if single and len(s.command["t"]):
                ax.step(s.command["t"], s.command[fin], where="post", alpha=0.6, label=f"{name} (commanded)")
        ax.axhline(fin_limit, color="k", linestyle=":", linewidth=1)
        ax.axhline(-fin_limit, color="k", linestyle=":", linewidth=1)
        ax.set_ylabel(f"{fin} [rad]")
        ax.grid(alpha=0.3)
    _legend_beside(axes[0])
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}: fin deflections (actual) and limits")
    fig.tight_layout()
    files.append(out_dir / f"{prefix}fins.png")
    fig.savefig(files[-1], dpi=90)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 7))
    for name, s in series.items():
        ax.plot(_vehicle(s)["y"], _vehicle(s)["x"], label=name)
    path = next((s.path_xy_ned for s in series.values() if s.path_xy_ned is not None and len(s.path_xy_ned)), None)
    if path is not None:
        ax.plot(path[:, 1], path[:, 0], color="k", linestyle="--", label="path")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    for name, s in series.items():
        if len(s.ground_truth.get("t", [])):
            ax.plot(s.odometry["y"], s.odometry["x"], linestyle=":", label=f"{name} (estimate)")
    _legend_beside(ax)
    ax.set_title(f"{title}: XY track")
    fig.tight_layout()
    files.append(out_dir / f"{prefix}track.png")
    fig.savefig(files[-1], dpi=90)
    plt.close(fig)
    if any(len(s.ground_truth.get("t", [])) for s in series.values()):
        files.append(_navigation_figure(series, out_dir / f"{prefix}navigation.png", title))
    return files


def _legend_beside(ax) -> None:
    """The legend to the right of the axes: it never hides a curve, and costs no search for a free spot.

    (``loc="best"`` tests every vertex of every line against each candidate spot: 0.6 s of the
    demo's 1.2 s of figures for 60 001-sample series.)
    """
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize="small")


def _vehicle(s):
    """What the vehicle did: the ground truth of a run flown on the estimate, else its odometry."""
    return s.ground_truth if len(s.ground_truth.get("t", [])) else s.odometry


def _navigation_figure(series: dict, file: Path, title: str) -> Path:
    """The estimate against the truth: horizontal error with its 3 sigma, depth and heading errors."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for name, s in series.items():
        truth, est, cov = s.ground_truth, s.odometry, s.estimate_covariance
        if not len(truth.get("t", [])):
            continue
        t = est["t"]
        north, east = (np.interp(t, truth["t"], truth[k]) for k in ("x", "y"))
        axes[0].plot(t, np.hypot(est["x"] - north, est["y"] - east), label=f"{name}: |error|")
        if len(cov.get("t", [])):
            sigma = np.sqrt(cov["pose"][:, 0, 0] + cov["pose"][:, 1, 1])
            axes[0].plot(cov["t"], 3.0 * sigma, linestyle="--", label=f"{name}: 3 sigma")
        axes[1].plot(t, est["z"] - np.interp(t, truth["t"], truth["z"]), label=name)
        heading = np.angle(np.exp(1j * (est["psi"] - np.interp(t, truth["t"], np.unwrap(truth["psi"])))))
        axes[2].plot(t, np.degrees(heading), label=name)
    for ax, label in zip(axes, ("horizontal error [m]", "depth error [m]", "heading error [deg]")):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        _legend_beside(ax)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{title}: navigation estimate against the truth")
    fig.tight_layout()
    fig.savefig(file, dpi=90)
    plt.close(fig)
    return file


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
    figures = comparison_figures(series, out_dir / "figures", fin_limit, scenario.name)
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
    images = "".join(
        f'<figure><img alt="{html.escape(f.stem)}" src="data:image/png;base64,'
        f'{base64.b64encode(f.read_bytes()).decode()}"><figcaption>{html.escape(f.name)}</figcaption></figure>'
        for f in figures)
    bags = "".join(f"<li>{html.escape(n)}: <code>{html.escape(str(r['bag']))}</code></li>" for n, r in runs.items())
    cut_short = "".join(f'<p class="warning"><strong>{html.escape(n)}: cut short</strong>: '
                        f'{html.escape(str(r.get("stop_reason", "")))}. Its metrics cover only what ran.</p>'
                        for n, r in runs.items() if not r.get("completed", True))
    page = f"""<!doctype html>
<html><head><meta charset="utf-8"><title>INFANTE mission: {html.escape(scenario.name)}</title>
<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:4px 10px;text-align:right}}th{{text-align:left}}img{{max-width:100%}}</style>
</head><body>
<h1>INFANTE mission: {html.escape(scenario.name)}</h1>
<p>{html.escape(scenario.description)}</p>
<p>Duration {scenario.duration_s:g} s of sim time; controllers: {html.escape(', '.join(runs))}.</p>
{cut_short}
<h2>Metrics</h2>
<table><tr><th>metric</th>{''.join(f'<th>{html.escape(n)}</th>' for n in metrics)}</tr>{''.join(rows)}</table>
{laws_html(laws, scenario)}
<h2>Figures</h2>{images}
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


def _fmt(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return fmt.format(value)
