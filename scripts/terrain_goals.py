#!/usr/bin/env python3
"""Measure issue 44's terrain-following goals on the pure core, and print them against their bounds.

  terrain_goals.py                 the survey and 20 dispersed seabeds per controller
  terrain_goals.py --seabeds N     N dispersed seabeds per controller (0: the survey only)
  terrain_goals.py --docs          also docs/results/terrain.md
  terrain_goals.py --json F        every run's figures

**The survey** (`terrain_survey`): 1 km north at 2 m/s, 10 m above a seabed that rises 30 m over a
15 % slope and then carries a 10 m ridge, flown on the estimate (the DVL's four beams give the
altitude; the altitude mode the depth setpoint), each controller with the slope as feed-forward and
without it. **Dispersed seabeds**: the same survey over seabeds drawn from a seed (a slope of 5-20 %
up or down, 100-300 m long, starting 100-400 m along the track; a ridge 3-12 m high, 15-40 m across,
500-900 m along; a roughness of 0-0.5 m RMS), each controller on each. Per run: the true altitude's
least value and its error RMS against the 10 m asked (after 30 s), bottom lock, whether the vehicle
was lost (its envelope, or the hull on the seabed). Exit 1 when a goal is missed, 2 on bad arguments.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

from _common import ArgumentParser, output_file_problem, process_pool  # noqa: E402

CONTROLLERS = ("mpc", "gs")
SEABED_SEED = 44


def dispersed_seabed(index: int) -> dict:
    """The ``index``-th dispersed seabed's fields (infante_sim.seabed.synthetic_seabed), from :data:`SEABED_SEED`."""
    import numpy as np

    rng = np.random.default_rng([SEABED_SEED, index])
    grade = float(rng.uniform(5.0, 20.0)) * (1.0 if rng.random() < 0.5 else -1.0)
    start = float(rng.uniform(100.0, 400.0))
    length = float(rng.uniform(100.0, 300.0))
    ridge = {"height_m": float(rng.uniform(3.0, 12.0)), "width_m": float(rng.uniform(15.0, 40.0)),
             "north_m": float(rng.uniform(500.0, 900.0))}
    return {"mean_depth_m": 80.0, "slope_pct": grade, "slope_from_m": start, "slope_to_m": start + length,
            "ridges": [ridge], "roughness_rms_m": float(rng.uniform(0.0, 0.5)), "seed": int(index)}


def one(job: tuple) -> dict:
    """One run: (label, controller, slope feed-forward, seabed fields or None) -> its figures."""
    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario

    label, controller, feedforward, seabed = job
    scenario = load_scenario("terrain_survey")
    terrain = dict(scenario.terrain, slope_feedforward=feedforward)
    initial = scenario.initial
    if seabed is not None:
        terrain["seabed"] = seabed
        initial = dict(initial, depth_m=seabed["mean_depth_m"] - terrain["altitude_m"])
    scenario = dataclasses.replace(scenario, terrain=terrain, initial=initial,
                                   guidance=dict(scenario.guidance, depth_m=initial["depth_m"]))
    start = time.perf_counter()
    row = {"label": label, "controller": controller, "slope_feedforward": feedforward, "seabed": seabed}
    try:
        out = run_scenario_core(scenario, controller)
    except ValueError as exc:  # the loop gave out (a measurement no controller takes): the vehicle is lost
        return dict(row, lost=" ".join(str(exc).split())[:160], altitude_min_m=math.nan,
                    altitude_error_rms_m=math.nan, bottom_lock_fraction=math.nan, wall_s=time.perf_counter() - start)
    m = out["metrics"]
    return dict(row, lost=m.get("lost", ""), altitude_min_m=m["altitude_min_m"],
                altitude_error_rms_m=m["altitude_error_rms_m"], altitude_error_max_m=m["altitude_error_max_m"],
                bottom_lock_fraction=m["bottom_lock_fraction"], pitch_max_abs_rad=m["pitch_max_abs_rad"],
                wall_s=time.perf_counter() - start)


def goals_of(rows: list[dict], min_altitude_m: float) -> tuple[list[tuple], str]:
    from _results import markdown_table

    goals = []
    survey = {(r["controller"], r["slope_feedforward"]): r for r in rows if r["label"] == "survey"}
    for c in CONTROLLERS:
        on, off = survey[(c, True)], survey[(c, False)]
        for ff, r in ((True, on), (False, off)):
            kept = not r["lost"] and r["altitude_min_m"] >= min_altitude_m
            why = f"; {r['lost']}" if r["lost"] else ""
            goals.append((f"survey, {c}, slope feed-forward {'on' if ff else 'off'}: the least true altitude "
                          f"(10 m asked; error RMS {r['altitude_error_rms_m']:.3f} m, largest "
                          f"{r.get('altitude_error_max_m', math.nan):.2f} m; bottom lock "
                          f"{100 * r['bottom_lock_fraction']:.1f} % of the time{why})",
                          r["altitude_min_m"], f">= {min_altitude_m:g} m", kept))
        if not (on["lost"] or off["lost"]):
            goals.append((f"survey, {c}: the altitude error RMS with the slope as feed-forward over without",
                          on["altitude_error_rms_m"] / off["altitude_error_rms_m"], "< 1", on["altitude_error_rms_m"]
                          < off["altitude_error_rms_m"]))
    table_rows = []
    for c in CONTROLLERS:
        dispersed = [r for r in rows if r["label"] == "dispersed" and r["controller"] == c]
        if not dispersed:
            continue
        kept = [r for r in dispersed if not r["lost"] and r["altitude_min_m"] >= min_altitude_m]
        worst = min(dispersed, key=lambda r: r["altitude_min_m"] if math.isfinite(r["altitude_min_m"]) else -1e9)
        goals.append((f"dispersed seabeds, {c}: the runs that kept at least {min_altitude_m:g} m of altitude "
                      f"(the least {worst['altitude_min_m']:.2f} m, over a {worst['seabed']['slope_pct']:.1f} % slope "
                      f"and a {worst['seabed']['ridges'][0]['height_m']:.1f} m ridge)",
                      f"{len(kept)}/{len(dispersed)}", "all", len(kept) == len(dispersed)))
        rms = sorted(r["altitude_error_rms_m"] for r in dispersed if math.isfinite(r["altitude_error_rms_m"]))
        table_rows.append([c, f"{len(kept)}/{len(dispersed)}", f"{worst['altitude_min_m']:.2f}",
                           f"{rms[len(rms) // 2]:.3f}" if rms else "nan", f"{rms[-1]:.3f}" if rms else "nan"])
    table = markdown_table(["controller", "kept", "least altitude [m]", "altitude error RMS, median [m]",
                            "altitude error RMS, worst [m]"], table_rows) if table_rows else ""
    return goals, table


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seabeds", type=int, default=20, help="dispersed seabeds per controller (default 20)")
    parser.add_argument("--json", type=Path, help="write every run's figures here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/terrain.md")
    args = parser.parse_args(argv)
    if not 0 <= args.seabeds <= 10_000:
        print(f"terrain_goals.py: --seabeds must be in [0, 10000], got {args.seabeds}", file=sys.stderr)
        return 2
    problem = output_file_problem(str(args.json) if args.json is not None else None, "--json")
    if problem:
        print(f"terrain_goals.py: {problem}", file=sys.stderr)
        return 2
    from infante_missions.scenario import load_scenario

    min_altitude = float(load_scenario("terrain_survey").terrain["min_altitude_m"])
    jobs = [("survey", c, ff, None) for c in CONTROLLERS for ff in (True, False)]
    jobs += [("dispersed", c, True, dispersed_seabed(i)) for i in range(args.seabeds) for c in CONTROLLERS]
    start = time.perf_counter()
    with process_pool(2) as pool:
        rows = list(pool.map(one, jobs))
    wall = time.perf_counter() - start
    goals, table = goals_of(rows, min_altitude)
    from _results import goals_json, goals_table, print_goals, write_results

    print_goals(f"terrain goals: {len(rows)} runs on the pure core in {wall:.0f} s", goals)
    if table:
        print(table)
    if args.json:
        goals_json(args.json, goals, rows)
    if args.docs:

        body = (f"{len(rows)} runs on the pure core in {wall:.0f} s: `terrain_survey` (1 km at 2 m/s, 10 m above "
                "a seabed rising 30 m over a 15 % slope, then a 10 m ridge; on the estimate, the DVL's four beams "
                "giving the altitude), each controller with and without the slope as feed-forward, and "
                f"{args.seabeds} dispersed seabeds per controller (seed {SEABED_SEED}; see the script). The "
                f"altitude is the true one; a run is kept when it stays inside its envelope and above "
                f"{min_altitude:g} m (the altitude mode's minimum).\n\n" + goals_table(goals))
        if table:
            body += "\n\n## Dispersed seabeds\n\n" + table
        page = write_results("terrain.md", "Terrain goals (issue 44)", "scripts/terrain_goals.py --docs", body)
        print(f"wrote {page}")
    return 0 if all(g[3] for g in goals) else 1


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
