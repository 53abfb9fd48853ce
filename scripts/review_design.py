#!/usr/bin/env python3
"""Design review of both controllers: what MATLAB's MPC review() and diskmargin report.

For the gain-scheduled controller (the package's bank) and every MPC preset, at each review
speed (1.0 .. 2.5 m/s every 0.25): closed-loop poles (for the MPC, of its unconstrained
linear equivalent), disk margins at the plant input and output (loop at a time and
simultaneous) with the fins' 0.1 s lag, delay margins, peak |S| and |T|; gamma and the
full-order gamma of the design points; the MPC's Hessian, constraint conflicts and
steady-state offset; over the 0.05 m/s grid the GS spectral radius and the worst simultaneous
disk margins of the sampled loop as flown (0.1 s, ZOH, the node's own controller matrices),
its slowest mode, its discrete-time LPV rate bound against the rate the speed filter allows,
the slowest full-range speed triangle that diverges, and the continuous LPV rate bound (see
infante_control.design.review). Every claim is a check: the JSON's ``checks`` and
``failed_checks``, a red row in the HTML.

  review_design.py                              # prints the headline figures
  review_design.py --json review.json --html review.html
  review_design.py --bank other_bank.json --presets seed tuned

Exit status: 0 when every check holds, 4 when one fails (each failure printed on stderr, the
JSON and the HTML still written), 2 on bad arguments or an unreadable bank, preset or output path.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import base64
import io
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, exit_with, number, output_file_problem  # noqa: E402

#: Exit status when a check of the review fails (a claim the design does not meet); 2 is bad input.
CHECK_FAILED = 4


def fail(message: str) -> int:
    print(f"review_design.py: error: {message}", file=sys.stderr)
    return 2


def _figure_png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _sensitivity_axes(plt, title: str):
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    fig.suptitle(title)
    for col, where in enumerate(("input", "output")):
        axes[0, col].set_title(f"|L| of the first channel, broken at the plant {where}", fontsize=9)
        axes[0, col].axhline(1.0, color="k", linewidth=0.5)
        axes[1, col].set_title(f"sigma_max of S (solid) and T (dashed) at the plant {where} [dB]", fontsize=9)
        axes[1, col].set_xlabel("frequency [rad/s]")
        for row in (0, 1):
            axes[row, col].grid(True, which="both", linewidth=0.3)
    return fig, axes


def _plot_curves(axes, omega, curves: dict, label: str, color) -> None:
    for col, where in enumerate(("input", "output")):
        c = curves[where]
        axes[0, col].loglog(omega, c["L_diag"][:, 0], color=color, label=label)
        axes[1, col].semilogx(omega, 20 * np.log10(np.maximum(c["S"], 1e-12)), color=color)
        axes[1, col].semilogx(omega, 20 * np.log10(np.maximum(c["T"], 1e-12)), "--", color=color, linewidth=0.8)


def figures(params, bank, presets: dict) -> list[tuple[str, str]]:
    """Loop gain and sigma_max of S and T at the plant input and output, per review speed, per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from infante_control.common.autopilot import PlantFamily
    from infante_control.design import analysis
    from infante_control.design.bank_design import HEADING, VERTICAL
    from infante_control.design.review import PLOT_OMEGA, REVIEW_SPEEDS, mpc_loops_with_lag
    from infante_control.mpc.autopilot import MpcAutopilot

    family = PlantFamily(params)
    colors = plt.cm.viridis(np.linspace(0, 0.9, len(REVIEW_SPEEDS)))
    out = []
    for spec in (VERTICAL, HEADING):
        points = bank["loops"][spec.name]["points"]
        title = f"Gain-scheduled {spec.name} loop, fin lag {spec.fin_lag_s} s (continuous, frozen speed)"
        fig, axes = _sensitivity_axes(plt, title)
        for speed, color in zip(REVIEW_SPEEDS, colors):
            curves = analysis.sensitivity_curves(analysis.frozen_loop(family, spec, points, speed), PLOT_OMEGA)
            _plot_curves(axes, PLOT_OMEGA, curves, f"{speed:.2f} m/s", color)
        axes[0, 0].legend(fontsize=7)
        out.append((title, _figure_png(fig)))
    for name, preset in presets.items():
        autopilot = MpcAutopilot(params, preset)
        ts = preset.vertical.sample_time_s
        omega = np.logspace(-3, np.log10(0.95 * np.pi / ts), 300)
        for loop in ("vertical", "heading"):
            title = f"MPC {name}: {loop} loop, unconstrained equivalent at Ts {ts} s with the fin lag"
            fig, axes = _sensitivity_axes(plt, title)
            drawn = False
            for speed, color in zip(REVIEW_SPEEDS, colors):
                loops = mpc_loops_with_lag(autopilot, loop, speed, params.fin_time_constant)
                closed = loops["input"].feedback(np.eye(loops["input"].ninputs))
                if np.max(np.abs(closed.poles())) >= 1.0:
                    continue  # unstable: sensitivities mean nothing (the table says so)
                _plot_curves(axes, omega, analysis.loop_curves(loops, omega), f"{speed:.2f} m/s", color)
                drawn = True
            if drawn:
                axes[0, 0].legend(fontsize=7)
                out.append((title, _figure_png(fig)))
            else:
                plt.close(fig)
                out.append((title + ": unstable at every speed, no curves", ""))
    return out


def checks_rows(doc: dict, fmt=str) -> list[str]:
    """The HTML rows of the review's checks; a failing one is red and says FAILS."""
    from html import escape

    rows = []
    for c in doc["checks"]:
        style = "" if c["holds"] else " style='background:#f8c8c8;font-weight:bold'"
        rows.append(f"<tr{style}><td style='text-align:left'>{escape(c['check'])}</td>"
                    f"<td>{'holds' if c['holds'] else 'FAILS'}</td><td>{fmt(c['value'])}</td>"
                    f"<td>{escape(c['bound'])}</td><td style='text-align:left'>{escape(c['claim'])}</td></tr>")
    return rows


def verdict(doc: dict) -> int:
    """Print each failed check on stderr; the exit status: 0 when every check holds, CHECK_FAILED otherwise."""
    for c in doc["checks"]:
        if not c["holds"]:
            print(f"review_design.py: check {c['check']} FAILS: {c['value']} (bound {c['bound']}): {c['claim']}",
                  file=sys.stderr)
    if not doc["all_checks_hold"]:
        return CHECK_FAILED
    print(f"all {len(doc['checks'])} checks hold")
    return 0


def html_document(doc: dict, figures: list[tuple[str, str]]) -> str:
    """The HTML review: headline table, per-speed tables for each controller, the figures."""
    from html import escape

    def fmt(v):
        if v is None:
            return "n/a"
        if isinstance(v, float):
            return f"{v:.4g}"
        return escape(str(v))

    rows = []
    for key in ("gs_gain_variation_rel", "gs_spectral_radius_max", "gs_disk_margin_input_min",
                "gs_sampled_disk_margin_input_min", "gs_vertical_slowest_time_constant_s", "lpv_rate_bound_mps2",
                "lpv_quadratically_stable", "lpv_discrete_rate_bound_mps2", "mpc_seed_stable",
                "mpc_seed_unstable_poles"):
        rows.append(f"<tr><th>{key}</th><td>{fmt(doc.get(key))}</td></tr>")
    check_rows = checks_rows(doc, fmt)
    verdict = "all hold" if doc["all_checks_hold"] else "FAILED: " + escape(", ".join(doc["failed_checks"]))
    parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'><title>INFANTE design review</title>",
             "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin:1em 0}"
             "td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}th{background:#eee}</style></head><body>",
             "<h1>INFANTE design review</h1>",
             f"<p>Plant hash {fmt(doc['plant_hash'])}, bank {fmt(doc['bank_content_hash'])}, fin lag "
             f"{fmt(doc['fin_lag_s'])} s. Disk margins are balanced (skew 0): alpha = 0.5 means every simultaneous "
             "gain change within [0.6, 1.67] and phase within +/-28 deg keeps the loop stable.</p>",
             "<h2>Headline</h2><table>", *rows, "</table>",
             f"<h2>Checks: {verdict}</h2>"
             "<table><tr><th>check</th><th>result</th><th>value</th><th>bound</th><th>claim</th></tr>",
             *check_rows, "</table>"]
    for name, loop in doc["gs"].items():
        parts.append(f"<h2>Gain-scheduled: {name} loop</h2>")
        parts.append("<table><tr><th>speed [m/s]</th><th>gamma (SOF)</th><th>gamma full order</th>"
                     "<th>filter [rad/s]</th></tr>")
        for p in loop["design_points"]:
            parts.append(f"<tr><td>{fmt(p['speed'])}</td><td>{fmt(p['gamma_lmi'])}</td>"
                         f"<td>{fmt(p['gamma_full_order'])}</td><td>{fmt(p['filter_rad_s'])}</td></tr>")
        parts.append("</table>")
        d, tri = loop["lpv_discrete"], loop["periodic_speed"]["slowest_unstable"]
        parts.append(f"<p>gain variation 1.0 -> 2.5 m/s: {fmt(loop['gain_variation_rel'])}; spectral radius of the "
                     f"sampled loop (max over the grid): {fmt(loop['spectral_radius_max'])}; sampled simultaneous "
                     f"disk margins (min over the grid) input {fmt(loop['sampled_disk_margin_input_min'])}, output "
                     f"{fmt(loop['sampled_disk_margin_output_min'])}; slowest mode "
                     f"{fmt(loop['slowest_time_constant_s'])} s; rate bound of the sampled loop as flown "
                     f"{fmt(d['rate_bound_mps2'])} m/s^2 (the speed filter allows "
                     f"{fmt(loop['scheduling_rate_limit_mps2'])}; fine-grid check "
                     f"{fmt(d['fine_grid_worst_eigenvalue'])}); slowest diverging full-range speed triangle "
                     f"{'none up to 60 samples' if tri is None else fmt(tri['rate_mps2']) + ' m/s^2'}; continuous "
                     f"interpolated loop's LPV rate bound {fmt(loop['lpv']['rate_bound_mps2'])} m/s^2 "
                     f"(quadratically stable: {fmt(loop['lpv'].get('quadratically_stable'))})</p>")
        parts.append("<table><tr><th>speed</th><th>max Re(pole) [1/s]</th><th>DM input each</th>"
                     "<th>DM input simult.</th><th>DM output each</th><th>DM output simult.</th>"
                     "<th>delay margin input [s]</th><th>peak |S| in</th><th>peak |T| in</th><th>peak |S| out</th>"
                     "<th>peak |T| out</th><th>spectral radius</th></tr>")
        for p in loop["points"]:
            mi, mo = p["margins"]["input"], p["margins"]["output"]
            parts.append(
                f"<tr><td>{fmt(p['speed_mps'])}</td><td>{fmt(p['max_real_pole'])}</td>"
                f"<td>{', '.join(fmt(a) for a in mi['disk_margin_loop_at_a_time'])}</td>"
                f"<td>{fmt(mi['disk_margin_simultaneous'])}</td>"
                f"<td>{', '.join(fmt(a) for a in mo['disk_margin_loop_at_a_time'])}</td>"
                f"<td>{fmt(mo['disk_margin_simultaneous'])}</td>"
                f"<td>{', '.join(fmt(a) for a in mi['delay_margin_s'])}</td><td>{fmt(mi['peak_S'])}</td>"
                f"<td>{fmt(mi['peak_T'])}</td><td>{fmt(mo['peak_S'])}</td><td>{fmt(mo['peak_T'])}</td>"
                f"<td>{fmt(p['spectral_radius_sampled'])}</td></tr>")
        parts.append("</table>")
    for name, mpc in doc["mpc"].items():
        parts.append(f"<h2>MPC preset <code>{escape(name)}</code></h2><p>{escape(mpc['description'])}</p>")
        for loop, points in mpc["loops"].items():
            parts.append(f"<h3>{loop} loop (unconstrained linear equivalent)</h3><table><tr><th>speed</th>"
                         "<th>stable</th><th>spectral radius</th><th>unstable poles s [1/s]</th>"
                         "<th>Hessian min eig</th>"
                         "<th>Hessian cond.</th><th>offset to a reference step</th><th>conflicts</th>"
                         "<th>DM input each</th><th>DM input simult.</th><th>delay margin input [s]</th>"
                         "<th>peak |S| in</th></tr>")
            for p in points:
                mi = p.get("margins", {}).get("input", {})
                unstable = "; ".join(f"{a:+.3f} {b:+.3f}j" for a, b in p["unstable_poles_s"]) or "none"
                parts.append(
                    f"<tr><td>{fmt(p['speed_mps'])}</td><td>{fmt(p['stable'])}</td><td>{fmt(p['spectral_radius'])}</td>"
                    f"<td>{unstable}</td><td>{fmt(p['hessian_min_eigenvalue'])}</td>"
                    f"<td>{fmt(p['hessian_condition'])}</td><td>{fmt(p['steady_state_offset_reference'])}</td>"
                    f"<td>{fmt('; '.join(p['constraint_conflicts']) or 'none')}</td>"
                    f"<td>{', '.join(fmt(a) for a in mi.get('disk_margin_loop_at_a_time', [])) or 'n/a'}</td>"
                    f"<td>{fmt(mi.get('disk_margin_simultaneous'))}</td>"
                    f"<td>{', '.join(fmt(a) for a in mi.get('delay_margin_s', [])) or 'n/a'}</td>"
                    f"<td>{fmt(mi.get('peak_S'))}</td></tr>")
            parts.append("</table>")
    parts.append("<h2>Figures</h2>")
    for title, png in figures:
        parts.append(f"<h3>{escape(title)}</h3>" + (f"<img alt='{escape(title)}' src='data:image/png;base64,{png}'>"
                                                     if png else ""))
    parts.append("</body></html>")
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", type=Path, help="write the review document here")
    parser.add_argument("--html", type=Path, help="write the HTML review (tables and plots) here")
    parser.add_argument("--bank", type=Path, help="controller bank (default: the package's)")
    parser.add_argument("--presets", nargs="+", help="MPC presets to review (default: all)")
    parser.add_argument("--grid-step", type=number(0.01, 1.5, unit="m/s"), default=0.05,
                        help="speed grid of the spectral radius and disk margin figures [m/s] (default 0.05; the "
                             "LPV certificates are always solved every 0.05 m/s)")
    parser.add_argument("--quick", action="store_true",
                        help="seek the LPV certificates at the rate the speed filter allows only, not the largest "
                             "rate (about a fifth of the time)")
    args = parser.parse_args(argv)
    if not 0.01 <= args.grid_step <= 1.5:
        return fail(f"--grid-step: {args.grid_step} m/s is outside [0.01, 1.5] m/s")
    warnings.filterwarnings("ignore", message="Solution may be inaccurate")
    for option, path in (("--json", args.json), ("--html", args.html)):
        if why := output_file_problem(None if path is None else str(path), option):
            return fail(why)

    from infante_control.design.review import review
    from infante_control.mpc.autopilot import load_preset, preset_names
    from infante_control.scheduled.bank import BankError, load_bank
    from infante_missions.report import json_ready
    from infante_sim.params import load_parameters

    params = load_parameters()
    try:
        bank = load_bank(args.bank, params=params)
    except BankError as exc:
        return fail(f"--bank: {exc}")
    names = args.presets or preset_names()
    presets = {}
    for name in names:
        try:
            presets[name] = load_preset(name)
        except (ValueError, KeyError) as exc:
            return fail(f"--presets: {name!r}: {exc} (known: {', '.join(preset_names())})")
    start = time.perf_counter()
    doc = json_ready(review(params, bank, presets, args.grid_step, quick=args.quick))
    doc["review_seconds"] = time.perf_counter() - start
    print(f"gain-scheduled: gain variation 1.0 -> 2.5 m/s {doc['gs_gain_variation_rel']:.3f}, spectral radius max "
          f"{doc['gs_spectral_radius_max']:.5f}, simultaneous input disk margin (with lag) min "
          f"{doc['gs_disk_margin_input_min']:.3f}, LPV rate bound {doc['lpv_rate_bound_mps2']:g} m/s^2 "
          f"(quadratically stable: {doc['lpv_quadratically_stable']})")
    print(f"gain-scheduled, sampled as flown: input disk margin min {doc['gs_sampled_disk_margin_input_min']:.3f}, "
          f"vertical slowest mode {doc['gs_vertical_slowest_time_constant_s']:.2f} s, discrete LPV rate bound "
          f"{doc['lpv_discrete_rate_bound_mps2']:g} m/s^2")
    for name, mpc in doc["mpc"].items():
        v2 = next(p for p in mpc["loops"]["vertical"] if abs(p["speed_mps"] - 2.0) < 1e-9)
        margin = v2.get("margins", {}).get("input", {}).get("disk_margin_simultaneous")
        print(f"MPC {name}: unconstrained loop stable at every speed: {mpc['stable_all_speeds']}; at 2 m/s "
              f"spectral radius {v2['spectral_radius']:.5f}, unstable poles {v2['unstable_poles_s'] or 'none'}, "
              f"simultaneous input disk margin {'n/a' if margin is None else f'{margin:.3f}'}")
    try:
        if args.json:
            args.json.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")
            print(f"wrote {args.json}")
        if args.html:
            args.html.write_text(html_document(doc, figures(params, bank, presets)), encoding="utf-8")
            print(f"wrote {args.html}")
    except OSError as exc:
        return fail(f"cannot write the review: {exc}")
    return verdict(doc)


if __name__ == "__main__":
    exit_with(main)
