#!/usr/bin/env python3
"""Measure the navigation goals (issue 25) on the pure core and print them against their bounds.

  navigation_goals.py                 # 5 seeds of the lawnmower per controller, and the fault scenarios
  navigation_goals.py --seeds 10 --json nav.json

The lawnmower (four 200 m legs at 15 m, DVL + IMU + pressure, the start known to 1 m) flown on
the estimate with each controller and each seed (the sensors' and the start's draws), and the
truth-fed lawnmower for the cross-track comparison; then the DVL dropout, the pressure outliers,
the gyro bias step and the surfacing. Exit 1 when a goal is missed, 2 on bad arguments.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

from _common import ArgumentParser, number, output_file_problem, process_pool  # noqa: E402

FAULTS = ("nav_dvl_dropout", "nav_pressure_outliers", "nav_gyro_bias_step", "nav_surfacing")


def _line_rms(out: dict, key: str, guidance: dict) -> float:
    """RMS of ``setpoint[key]`` on the straight legs, 20 s after each leg began."""
    import numpy as np

    from infante_control.guidance.core import build_guidance

    path = build_guidance(guidance).path
    sp = out["setpoint"]
    leg = sp["path_leg"].astype(int)
    on_line = np.array([path.segments[k][0] == "line" for k in leg])
    changed = np.concatenate([[False], np.diff(leg) != 0])
    start = np.maximum.accumulate(np.where(changed, sp["t"], sp["t"][0]))
    keep = on_line & (sp["t"] - start >= 20.0)
    return float(np.sqrt(np.mean(sp[key][keep] ** 2)))


def one(job: tuple[str, str, int]) -> dict:
    """One run: (scenario, controller, seed) -> its figures."""
    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario

    name, controller, seed = job
    scenario = dataclasses.replace(load_scenario(name), seed=seed)
    start = time.perf_counter()
    out = run_scenario_core(scenario, controller)
    row = {"scenario": name, "controller": controller, "seed": seed, "wall_s": time.perf_counter() - start}
    if name in ("nav_lawnmower", "lawnmower"):
        key = "true_cross_track_m" if name == "nav_lawnmower" else "cross_track_error_m"
        row["true_cross_track_lines_rms_m"] = _line_rms(out, key, scenario.guidance)
        if name == "nav_lawnmower":
            sp = out["setpoint"]
            sp["navigation_cross_error_m"] = sp["true_cross_track_m"] - sp["cross_track_error_m"]
            row["navigation_cross_error_lines_rms_m"] = _line_rms(out, "navigation_cross_error_m", scenario.guidance)
    if "navigation" in out:
        row.update(out["navigation"])
        est = out["estimate"]
        if name == "nav_lawnmower":
            row["nees_series"] = est["nees"].tolist()
        if name == "nav_dvl_dropout":
            import numpy as np

            w = (est["t"] >= 60.0) & (est["t"] <= 125.0)
            outside = ((np.abs(est["x"] - est["true_x"]) > 3 * est["sigma_x"])
                       | (np.abs(est["y"] - est["true_y"]) > 3 * est["sigma_y"]))
            row["dropout_outside_3sigma"] = int(np.sum(outside[w]))
            row["depth_held_max_m"] = float(np.max(np.abs(out["odometry"]["z"] - 15.0)))
        if name == "nav_pressure_outliers":
            import numpy as np

            burst = (est["t"] >= 59.0) & (est["t"] <= 65.0)
            row["depth_disturbance_m"] = float(np.max(np.abs(est["z"] - est["true_z"])[burst]))
    return row


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=number(1, 1000, integer=True), default=5,
                        help="lawnmower seeds per controller (default 5)")
    parser.add_argument("--workers", type=number(1, 64, integer=True), default=2)
    parser.add_argument("--json", type=Path, help="write every run's figures here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/navigation.md")
    args = parser.parse_args(argv)
    problem = output_file_problem(str(args.json) if args.json is not None else None, "--json")
    if problem:  # before the minutes of runs, not after them
        print(f"navigation_goals.py: {problem}", file=sys.stderr)
        return 2
    jobs = [("nav_lawnmower", c, s) for c in ("mpc", "gs") for s in range(args.seeds)]
    jobs += [("lawnmower", c, 0) for c in ("mpc", "gs")] + [(f, "mpc", 0) for f in FAULTS]
    start = time.perf_counter()
    with process_pool(args.workers) as pool:
        rows = list(pool.map(one, jobs))
    wall = time.perf_counter() - start
    lawn = [r for r in rows if r["scenario"] == "nav_lawnmower"]
    truth = {r["controller"]: r["true_cross_track_lines_rms_m"] for r in rows if r["scenario"] == "lawnmower"}
    fault = {r["scenario"]: r for r in rows if r["scenario"] in FAULTS}

    def worst(key, fn=max):
        return fn(r[key] for r in lawn)

    # one run's NEES carries its run-constant draws (the start's error, the AHRS heading bias): a 2.9 sigma
    # start keeps a whole run above the band; the band is a statement about the samples of many runs
    pooled_nees = sum(r["nees_in_band_fraction"] for r in lawn) / len(lawn)  # equal sample counts per run
    # Bar-Shalom's test over the Monte Carlo runs: at each instant the NEES averaged over N runs, times N, is
    # chi-square with 7 N degrees of freedom when the filter is consistent (its run-constant draws included)
    from scipy.stats import chi2

    band_rows = []
    for controller in ("mpc", "gs"):
        series = [r.pop("nees_series") for r in lawn if r["controller"] == controller]
        n = len(series)
        length = min(len(s) for s in series)
        average = [sum(s[k] for s in series) / n for k in range(length)]
        low, high = chi2.ppf(0.025, 7 * n) / n, chi2.ppf(0.975, 7 * n) / n
        band_rows.append((controller, n, sum(low <= a <= high for a in average) / length, low, high))
    average_nees = min(f for _, _, f, _, _ in band_rows)
    cross_ok = all(r["true_cross_track_lines_rms_m"] <= 2 * truth[r["controller"]]
                   + r["navigation_cross_error_lines_rms_m"] for r in lawn)
    goals = [
        ("lawnmower drift at the end [% of distance], worst", worst("drift_final_pct"), "<= 0.5",
         worst("drift_final_pct") <= 0.5),
        ("lawnmower largest drift after 100 m [%], worst", worst("drift_max_pct"), "<= 0.5",
         worst("drift_max_pct") <= 0.5),
        ("depth error RMS [m], worst", worst("depth_error_rms_m"), "<= 0.05", worst("depth_error_rms_m") <= 0.05),
        ("heading error RMS [deg], worst", worst("heading_error_rms_deg"), "<= 0.5",
         worst("heading_error_rms_deg") <= 0.5),
        (f"NEES inside its 95 % band, all runs' samples pooled (worst run {worst('nees_in_band_fraction', min):.3f}; "
         f"mean NEES {sum(r['nees_mean'] for r in lawn) / len(lawn):.2f}, 7 if consistent)", pooled_nees, ">= 0.90",
         pooled_nees >= 0.9),
        (f"NEES averaged over the {band_rows[0][1]} runs inside its 95 % band [{band_rows[0][3]:.2f}, "
         f"{band_rows[0][4]:.2f}] (Bar-Shalom), share of instants, worse controller", average_nees,
         "(reported)", True),
        ("true cross-track on the legs [m], worst (truth-fed: "
         f"mpc {truth['mpc']:.4f}, gs {truth['gs']:.4f})", worst("true_cross_track_lines_rms_m"),
         "<= 2 x truth-fed + navigation error", cross_ok),
        ("60 s DVL dropout: samples outside 3 sigma", fault["nav_dvl_dropout"]["dropout_outside_3sigma"], "0",
         fault["nav_dvl_dropout"]["dropout_outside_3sigma"] == 0),
        ("60 s DVL dropout: depth held [m]", fault["nav_dvl_dropout"]["depth_held_max_m"], "<= 0.2",
         fault["nav_dvl_dropout"]["depth_held_max_m"] <= 0.2),
        ("pressure outliers rejected (of 10)", fault["nav_pressure_outliers"]["pressure_rejected"], "10",
         fault["nav_pressure_outliers"]["pressure_rejected"] == 10),
        ("pressure outliers: depth estimate disturbed [m]", fault["nav_pressure_outliers"]["depth_disturbance_m"],
         "< 0.05", fault["nav_pressure_outliers"]["depth_disturbance_m"] < 0.05),
        ("gyro bias step: heading error RMS [deg]", fault["nav_gyro_bias_step"]["heading_error_rms_deg"], "<= 0.5",
         fault["nav_gyro_bias_step"]["heading_error_rms_deg"] <= 0.5),
        ("surfacing: error 5 s after the first fix [m]", fault["nav_surfacing"]["horizontal_error_after_fix_m"],
         f"<= {math.sqrt(5.991) * 2.5:.2f} (the fix's 95 % radius)",
         fault["nav_surfacing"]["horizontal_error_after_fix_m"] <= math.sqrt(5.991) * 2.5),
    ]
    print(f"navigation goals: {len(rows)} runs on the pure core in {wall:.0f} s ({args.workers} workers)")
    for label, value, bound, met in goals:
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        print(f"  {'met   ' if met else 'MISSED'} {label}: {shown} (goal {bound})")
    if args.json:
        args.json.write_text(json.dumps({"runs": rows, "goals": [
            {"goal": g[0], "value": g[1], "bound": g[2], "met": g[3]} for g in goals]}, indent=1, default=float))
    if args.docs:
        from _results import goals_table, write_results

        body = (f"{len(rows)} runs on the pure core ({args.seeds} lawnmower seeds per controller, the truth-fed "
                "lawnmower, the four fault scenarios), the worst of the runs where a goal is per run.\n\n"
                + goals_table(goals))
        command = f"scripts/navigation_goals.py --seeds {args.seeds} --docs"
        print(f"wrote {write_results('navigation.md', 'Navigation goals', command, body)}")
    return 0 if all(g[3] for g in goals) else 1


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
