#!/usr/bin/env python3
"""Issue 43's goals: a fleet in formation over a lossy acoustic channel, measured on the pure core and through ROS.

Every run is the fleet loop of infante_missions.fleet (each vehicle its own plant, gain-scheduled
depth controller and Lyapunov path follower; a consensus on the path parameters; the acoustic
channel's TDMA slots, delay and losses, seeded):

  periodic  3 vehicles, parallel lawnmower legs 50 m apart, 30 % loss, 2 s delay, a message per 4 s
            per vehicle, starting 30 m apart along-track: coordination error and convergence
  event     the same with event-triggered sending: messages per vehicle per minute, error
  harsh     50 % loss and 5 s delay: converged, in how long, bounded
  lost      one vehicle lost at 200 s (a complete graph): the others' coordination and paths
  scale     8 vehicles against 1 in the same run: sim seconds per wall second, the ratio
  campaign  N runs over loss 0-50 %, delay 0-5 s and a spread of 0-60 m: success (coordination error
            after 300 s <= 2 m) per loss bin, with Wilson intervals, and a figure (--figure)
  ros       periodic's run through ROS (infante_missions.fleet_stack: each vehicle's stack in its
            namespace, a coordination node each, the channel in the fleet's lockstep, one bag)
  ros_lost  lost's run through ROS: the loss reported, the run not completed, the others on
  ros_scale 8 vehicles' stacks with the recorder against one vehicle's stack, in the same run

  formation_goals.py                        # every section (about 10 min on 2 cores)
  formation_goals.py periodic event --json f.json
  formation_goals.py campaign --runs 200 --figure out/formation_success.png

What is not here: the fleet's report, live view and Foxglove layout (not built yet).
Exit status: 0 when every goal is met, 1 when one is missed, 2 on bad arguments.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, exit_with, number, output_file_problem, process_pool  # noqa: E402
from _results import goals_json, goals_table, print_goals, write_results  # noqa: E402

SECTIONS = ("periodic", "event", "harsh", "lost", "scale", "campaign", "ros", "ros_lost", "ros_scale")
#: The sections flown through ROS (infante_missions.fleet_stack: every vehicle's stack in its namespace).
ROS_SECTIONS = ("ros", "ros_lost", "ros_scale")
LOSS_BINS = ((0.0, 0.1), (0.1, 0.2), (0.2, 0.3), (0.3, 0.4), (0.4, 0.5))


def _scenario(**changes):
    from infante_missions.fleet import load_fleet

    base = load_fleet("lawnmower_three")
    coordination = dataclasses.replace(base.coordination, **changes.pop("coordination", {}))
    channel = dataclasses.replace(base.channel, **changes.pop("channel", {}))
    vehicles = changes.pop("vehicles", None)
    out = dataclasses.replace(base, coordination=coordination, channel=channel, **changes)
    return dataclasses.replace(out, vehicles=vehicles) if vehicles is not None else out


def one_ros(job: dict) -> dict:
    """One fleet run of ``job`` through ROS (or, for ros_scale's one vehicle, a single stack): its figures."""
    import shutil
    import tempfile

    from infante_missions.fleet import fleet_metrics, fleet_series_from_bag, formation_vehicles, vehicle_scenario
    from infante_missions.fleet_stack import run_fleet_stacks
    from infante_missions.stack import run_in_process
    from infante_ros.discovery import pick_domain

    changes = dict(job.get("changes", {}))
    if "formation" in job:
        changes["vehicles"] = formation_vehicles(**job["formation"])
    scenario = _scenario(**changes)
    work = Path(tempfile.mkdtemp(prefix="formation_ros_"))
    try:
        domain = pick_domain()
        singles = []
        if job.get("section") == "ros_scale":  # one vehicle's stack alone before and after the fleet: the same load
            for name in ("single_a", "single_b") if job.get("sandwich") else ():
                single = run_in_process(vehicle_scenario(scenario, 0), scenario.controller, work / name,
                                        domain_id=domain)
                singles.append(single.real_time_factor)
                if name == "single_a":
                    result = run_fleet_stacks(scenario, work / "bag", domain_id=domain)
        else:
            result = run_fleet_stacks(scenario, work / "bag", domain_id=domain)
        steps = int(round(scenario.duration_s / 0.01)) + 1
        dropped = {t: c for t, c in result.recorded.items() if t.endswith("/odometry") and c != steps}
        row = dict(job, rtf=result.real_time_factor, single_rtf=singles, completed=result.completed, lost=result.lost,
                   stop_reason=result.stop_reason, messages=result.messages, vehicles=len(scenario.vehicles),
                   sim_s=scenario.duration_s, dropped_odometry=dropped)
        if job.get("section") != "ros_scale":
            series = fleet_series_from_bag(scenario, work / "bag")
            m = fleet_metrics(series, result.lost)
            error = m.pop("coordination_error_m")
            row.update(m)
            if "lose_at" in job:
                after = series["t"] >= job["lose_at"] + 60.0
                row["survivors_error_max_m"] = float(max(error[after]))
        return row
    finally:
        shutil.rmtree(work, ignore_errors=True)


def one(job: dict) -> dict:
    """One fleet run of ``job``: its figures (no series)."""
    from infante_missions.fleet import formation_vehicles, run_fleet

    if job.get("section") in ROS_SECTIONS:
        return one_ros(job)
    changes = dict(job.get("changes", {}))
    if "formation" in job:
        changes["vehicles"] = formation_vehicles(**job["formation"])
    scenario = _scenario(**changes)
    start = time.perf_counter()
    out = run_fleet(scenario)
    wall = time.perf_counter() - start
    m = out["metrics"]
    error = m.pop("coordination_error_m")
    t = out["series"]["t"]
    row = dict(job, wall_s=wall, sim_s=scenario.duration_s, vehicles=len(scenario.vehicles),
               messages=out["messages"], lost={str(k): v for k, v in out["lost"].items()}, **m)
    row["error_after_300_s_max_m"] = float(max(error[t >= 300.0])) if (t >= 300.0).any() else math.nan
    if job.get("section") == "lost":
        after = t >= job["lose_at"] + 60.0
        row["survivors_error_max_m"] = float(max(error[after]))
        cross = out["series"]["cross_track"][after]
        row["survivors_cross_track_rms_m"] = float(math.sqrt(float((cross[~(cross != cross)] ** 2).mean())))
    return row


def jobs_of(section: str, runs: int, seed: int) -> list[dict]:
    if section == "periodic":
        return [{"section": section}]
    if section == "event":
        return [{"section": section, "changes": {"coordination": {"event_triggered": True}}}]
    if section == "harsh":
        return [{"section": section, "changes": {"channel": {"loss": 0.5, "delay_s": 5.0}}}]
    if section == "lost":
        return [{"section": section, "lose_at": 200.0, "changes": {"graph": "complete", "lose": {2: 200.0}}}]
    if section == "scale":
        jobs = []
        for n in (1, 8):  # one vehicle alone is a fleet of 2 whose second is lost at t = 0
            formation = {"kind": "parallel_lawnmower", "n": max(n, 2), "spacing_m": 50.0, "along_spread_m": 0.0}
            changes = {"duration_s": 120.0, "graph": "complete"} | ({"lose": {1: 0.0}} if n == 1 else {})
            jobs.append({"section": section, "n": n, "formation": formation, "changes": changes})
        return jobs
    if section == "ros":
        return [{"section": section}]
    if section == "ros_lost":
        return [{"section": section, "lose_at": 200.0, "changes": {"graph": "complete", "lose": {2: 200.0}}}]
    if section == "ros_scale":
        formation = {"kind": "parallel_lawnmower", "n": 8, "spacing_m": 50.0, "along_spread_m": 30.0}
        return [{"section": section, "sandwich": True, "formation": formation, "changes": {"duration_s": 60.0}}]
    if section == "campaign":
        import numpy as np

        rng = np.random.default_rng(seed)
        out = []
        for k in range(runs):
            loss, delay, spread = float(rng.uniform(0, 0.5)), float(rng.uniform(0, 5)), float(rng.uniform(0, 60))
            out.append({"section": section, "loss": loss, "delay_s": delay, "spread_m": spread,
                        "formation": {"kind": "parallel_lawnmower", "n": 3, "spacing_m": 50.0,
                                      "along_spread_m": spread / 2},
                        "changes": {"duration_s": 330.0, "seed": k,
                                    "channel": {"loss": loss, "delay_s": delay, "seed": 1000 + k}}})
        return out
    return []


def goals_of(section: str, rows: list[dict], periodic: dict | None) -> list[tuple]:
    out = []
    if section == "periodic":
        r = rows[0]
        out.append(("3 vehicles, 30 % loss, 2 s delay, 1 msg / 4 s, 30 m apart: converged (within 1 m) [s]",
                    f"{r['converged_s']:.1f}", "<= 150", r["converged_s"] <= 150.0))
        out.append(("  coordination error RMS after convergence [m]", f"{r['coordination_rms_after_m']:.3f}",
                    f"<= 1 (max {r['coordination_max_after_m']:.3f})", r["coordination_rms_after_m"] <= 1.0))
    elif section == "event":
        r = rows[0]
        per_min = [s / (r["sim_s"] / 60.0) for s in r["messages"]["sent"]]
        base = [s / (periodic["sim_s"] / 60.0) for s in periodic["messages"]["sent"]] if periodic else [math.nan]
        ratio = max(per_min) / (sum(base) / len(base))
        out.append(("event-triggered: messages per vehicle per minute (worst vehicle) / periodic's",
                    f"{ratio:.2f}", f"<= 1/3 ({max(per_min):.1f} against {sum(base) / len(base):.1f})",
                    ratio <= 1 / 3))
        err = r["coordination_rms_after_m"] / periodic["coordination_rms_after_m"] if periodic else math.nan
        out.append(("event-triggered: coordination error RMS after convergence / periodic's", f"{err:.2f}",
                    f"<= 1.5 ({r['coordination_rms_after_m']:.3f} m; converged at {r['converged_s']:.1f} s)",
                    err <= 1.5))
    elif section == "harsh":
        r = rows[0]
        ok = math.isfinite(r["converged_s"]) and r["coordination_max_after_m"] <= 1.0
        out.append(("50 % loss, 5 s delay: converged within 1 m, and stays [s]", f"{r['converged_s']:.1f}",
                    f"converges, bounded (max after {r['coordination_max_after_m']:.3f} m)", ok))
    elif section == "lost":
        r = rows[0]
        ok = r["vehicles_lost"] == 1 and r["survivors_error_max_m"] <= 1.0 and r["survivors_cross_track_rms_m"] <= 0.2
        out.append(("one vehicle lost at 200 s: the others' coordination error after 260 s (max) [m]",
                    f"{r['survivors_error_max_m']:.3f}",
                    f"<= 1, their cross-track RMS {r['survivors_cross_track_rms_m']:.3f} m <= 0.2, the loss "
                    f"reported ({r['vehicles_lost']} lost: {list(r['lost'].values())})", ok))
    elif section == "scale":
        one_v = next(r for r in rows if r["n"] == 1)
        eight = next(r for r in rows if r["n"] == 8)
        rtf1, rtf8 = one_v["sim_s"] / one_v["wall_s"], eight["sim_s"] / eight["wall_s"]
        out.append(("8 vehicles against 1 (pure core, same run): real-time factor ratio", f"{rtf8 / rtf1:.3f}",
                    f">= 0.1, no worse than linear in N (RTF {rtf8:.1f} against {rtf1:.1f})", rtf8 / rtf1 >= 0.1))
    elif section == "ros":
        r = rows[0]
        out.append(("through ROS (3 namespaced stacks, one process): converged (within 1 m) [s]",
                    f"{r['converged_s']:.1f}", "<= 150", r["completed"] and r["converged_s"] <= 150.0))
        out.append(("  through ROS: coordination error RMS after convergence [m]",
                    f"{r['coordination_rms_after_m']:.3f}", f"<= 1 (max {r['coordination_max_after_m']:.3f}; "
                    f"messages sent {r['messages']['sent']}, lost {r['messages']['lost']})",
                    r["coordination_rms_after_m"] <= 1.0))
    elif section == "ros_lost":
        r = rows[0]
        ok = (not r["completed"]) and list(r["lost"]) == ["/infante_3"] and r["survivors_error_max_m"] <= 1.0
        out.append(("through ROS, one vehicle lost at 200 s: the others' coordination error after 260 s (max) [m]",
                    f"{r['survivors_error_max_m']:.3f}", f"<= 1, the loss reported, the run not completed "
                    f"({r['stop_reason']})", ok))
    elif section == "ros_scale":
        fleet = rows[0]
        single = sum(fleet["single_rtf"]) / len(fleet["single_rtf"])
        ratio = fleet["rtf"] / single
        ok = ratio >= 0.1 and not fleet["dropped_odometry"] and fleet["completed"]
        out.append(("through ROS: 8 vehicles with the recorder against 1 vehicle's stack (before and after it, "
                    "one worker): RTF ratio", f"{ratio:.3f}", f">= 0.1 (RTF {fleet['rtf']:.1f} against "
                    f"{single:.1f}: {', '.join(f'{x:.1f}' for x in fleet['single_rtf'])}), no message dropped "
                    f"({len(fleet['dropped_odometry'])} odometry topics short)", ok))
    elif section == "campaign":
        from infante_missions.monte_carlo import wilson_interval as wilson

        for low, high in LOSS_BINS:
            inside = [r for r in rows if low <= r["loss"] < high]
            ok_runs = sum(r["error_after_300_s_max_m"] <= 2.0 for r in inside)
            lo, hi = wilson(ok_runs, len(inside))
            needed = high <= 0.3 + 1e-9
            met = (not needed) or bool(inside and ok_runs / len(inside) >= 0.99)
            out.append((f"campaign, loss {100 * low:.0f}-{100 * high:.0f} %: error after 300 s <= 2 m",
                        f"{ok_runs}/{len(inside)}", f"{'>= 99 %' if needed else 'printed'} (Wilson 95 % "
                        f"{100 * lo:.1f}-{100 * hi:.1f} %)", met))
    return out


def write_figure(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from infante_missions.monte_carlo import wilson_interval as wilson

    centres, rates, lows, highs = [], [], [], []
    for low, high in LOSS_BINS:
        inside = [r for r in rows if low <= r["loss"] < high]
        if not inside:
            continue
        ok = sum(r["error_after_300_s_max_m"] <= 2.0 for r in inside)
        lo, hi = wilson(ok, len(inside))
        centres.append(50 * (low + high))
        rates.append(100 * ok / len(inside))
        lows.append(100 * (ok / len(inside) - lo))
        highs.append(100 * (hi - ok / len(inside)))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.errorbar(centres, rates, yerr=[lows, highs], fmt="o-", capsize=4)
    ax.set_xlabel("message loss [%]")
    ax.set_ylabel("runs within 2 m after 300 s [%]")
    ax.set_title(f"formation campaign: {len(rows)} runs, delay 0-5 s, spread 0-60 m")
    ax.set_ylim(0, 105)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sections", nargs="*", help=f"some of {', '.join(SECTIONS)} (default: all)")
    parser.add_argument("--runs", type=number(1, 100_000, integer=True), default=200, help="campaign runs (200)")
    parser.add_argument("--seed", type=number(0, 2**31 - 1, integer=True), default=43)
    parser.add_argument("--workers", type=number(1, 64, integer=True), default=2)
    parser.add_argument("--json", type=Path, help="write every run's figures and the goals here")
    parser.add_argument("--figure", type=Path, help="the campaign's success against loss as a PNG")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/formation.md")
    args = parser.parse_args(argv)
    sections = args.sections or list(SECTIONS)
    for s in sections:
        if s not in SECTIONS:
            parser.error(f"section {s!r} is not one of {SECTIONS}")
    for flag, value in (("--json", args.json), ("--figure", args.figure)):
        problem = output_file_problem(str(value) if value is not None else None, flag)
        if problem:
            print(f"formation_goals.py: {problem}", file=sys.stderr)
            return 2
    if "event" in sections and "periodic" not in sections:
        sections.insert(sections.index("event"), "periodic")  # the event row's ratios are against it
    start = time.perf_counter()
    plan = [(s, j) for s in sections for j in jobs_of(s, args.runs, args.seed)]
    results: dict[str, list] = {s: [] for s in sections}
    with process_pool(args.workers) as pool:
        for (section, _), row in zip(plan, pool.map(one, [j for _, j in plan])):
            results[section].append(row)
    periodic = results.get("periodic", [None])[0]
    goals = [g for s in sections for g in goals_of(s, results[s], periodic)]
    print_goals("issue 43's goals (on the pure core, and through ROS where the row says so):", goals)
    print(f"{time.perf_counter() - start:.0f} s")
    if args.figure and results.get("campaign"):
        write_figure(results["campaign"], args.figure)
        print(f"wrote {args.figure}")
    if args.json:
        goals_json(args.json, goals, results)
        print(f"wrote {args.json}")
    if args.docs:
        from _results import RESULTS

        body = goals_table(goals)
        if results.get("campaign"):
            write_figure(results["campaign"], RESULTS / "formation_success.png")
            body += "\n\n![The campaign's success against the loss](formation_success.png)\n"
        page = write_results("formation.md", "A fleet in formation, on the pure core and through ROS",
                             "scripts/formation_goals.py --docs", body)
        print(f"wrote {page}")
    return 0 if all(g[3] for g in goals) else 1


if __name__ == "__main__":
    exit_with(main)
