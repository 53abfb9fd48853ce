#!/usr/bin/env python3
"""Measure issue 44's goals that the stack can fly today, and print them against their bounds.

  sea_goals.py                 the table (both depth controllers, head and following seas)
  sea_goals.py --docs          also docs/results/sea.md
  sea_goals.py --json F        every run's figures

`nav_waves`: depth held at 5 m in sea state 4 (Hs 1.88 m, Tp 8.8 s) at 2 m/s, on the estimate, the
pressure sensor reading the waves' dynamic pressure; with the estimator's wave states and without
them. The plant does not feel the waves yet (their loads are the issue's next step), so the rows about
broaching, the fins' activity against wave loads, the MPC's minimum depth and terrain are not measured
here: the figures below are what the depth measurement and its filter do. Exit 1 when a goal is
missed, 2 on bad arguments.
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

from _common import ArgumentParser, output_file_problem, process_pool  # noqa: E402

#: (label, the waves' direction [rad]: where they go; the vehicle heads north)
SEAS = (("head seas", math.pi), ("following seas", 0.0))
SETTLE_S = 30.0  # the filter's start left out


def one(job: tuple[str, float, str, bool]) -> dict:
    """One run: (sea label, direction, controller, wave filter) -> its figures."""
    import numpy as np

    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario

    label, direction, controller, wave_filter = job
    scenario = load_scenario("nav_waves")
    scenario = dataclasses.replace(scenario, waves=dict(scenario.waves, direction_rad=direction,
                                                        wave_filter=wave_filter))
    start = time.perf_counter()
    out = run_scenario_core(scenario, controller)
    e, cmd = out["estimate"], out["command"]
    keep = e["t"] > SETTLE_S
    raw = float(np.sqrt(np.nanmean((e["pressure_depth"] - e["true_z"])[keep] ** 2)))
    est = float(np.sqrt(np.mean((e["z"] - e["true_z"])[keep] ** 2)))
    late = cmd["t"] > SETTLE_S
    rates = {fin: float(np.sqrt(np.mean((np.diff(cmd[fin][late]) / np.diff(cmd["t"][late])) ** 2)))
             for fin in ("bow", "stern")}
    odo = out["odometry"]
    return {"sea": label, "controller": controller, "wave_filter": wave_filter, "raw_depth_error_rms_m": raw,
            "estimate_depth_error_rms_m": est, "ratio": est / raw, "nees_mean": out["navigation"]["nees_mean"],
            "bow_rate_rms": rates["bow"], "stern_rate_rms": rates["stern"],
            "true_depth_min_m": float(odo["z"][odo["t"] > SETTLE_S].min()),
            "true_depth_error_rms_m": float(np.sqrt(np.mean((odo["z"][odo["t"] > SETTLE_S] - 5.0) ** 2))),
            "wall_s": time.perf_counter() - start}


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", type=Path, help="write every run's figures here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/sea.md")
    args = parser.parse_args(argv)
    problem = output_file_problem(str(args.json) if args.json is not None else None, "--json")
    if problem:
        print(f"sea_goals.py: {problem}", file=sys.stderr)
        return 2
    jobs = [(label, direction, c, wf) for label, direction in SEAS for c in ("mpc", "gs") for wf in (True, False)]
    start = time.perf_counter()
    with process_pool(2) as pool:
        rows = list(pool.map(one, jobs))
    wall = time.perf_counter() - start
    by = {(r["sea"], r["controller"], r["wave_filter"]): r for r in rows}
    goals = []
    for label, _ in SEAS:
        for c in ("mpc", "gs"):
            on, off = by[(label, c, True)], by[(label, c, False)]
            goals.append((f"{label}, {c}: the estimate's depth error RMS over the raw pressure depth's "
                          f"({on['estimate_depth_error_rms_m']:.3f} of {on['raw_depth_error_rms_m']:.3f} m; "
                          f"mean NEES {on['nees_mean']:.1f}; without the wave states: ratio {off['ratio']:.3f}, "
                          f"mean NEES {off['nees_mean']:.1f})", on["ratio"], "<= 1/3", on["ratio"] <= 1.0 / 3.0))
            goals.append((f"{label}, {c}: the fins' rate RMS with the wave states over without, from the "
                          f"measurement alone (stern {on['stern_rate_rms']:.4f} of {off['stern_rate_rms']:.4f} rad/s; "
                          f"the true depth's error RMS {on['true_depth_error_rms_m']:.3f} against "
                          f"{off['true_depth_error_rms_m']:.3f} m; no wave loads in the plant yet)",
                          on["stern_rate_rms"] / off["stern_rate_rms"], "(reported)", True))
    print(f"sea goals: {len(rows)} runs on the pure core in {wall:.0f} s")
    for label, value, bound, met in goals:
        print(f"  {'met   ' if met else 'MISSED'} {label}: {value:.4g} (goal {bound})")
    if args.json:
        args.json.write_text(json.dumps({"runs": rows, "goals": [
            {"goal": g[0], "value": g[1], "bound": g[2], "met": g[3]} for g in goals]}, indent=1))
    if args.docs:
        from _results import goals_table, write_results

        body = (f"{len(rows)} runs of `nav_waves` on the pure core (depth 5 m, sea state 4, 2 m/s, on the "
                "estimate; each depth controller with the estimator's wave states and without them, head and "
                "following seas). The plant does not feel the waves yet: these are the depth measurement's "
                "figures.\n\n" + goals_table(goals))
        print(f"wrote {write_results('sea.md', 'Sea goals (issue 44, in part)', 'scripts/sea_goals.py --docs', body)}")
    return 0 if all(g[3] for g in goals) else 1


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
