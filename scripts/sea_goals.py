#!/usr/bin/env python3
"""Measure issue 44's wave goals on the pure core, and print them against their bounds.

  sea_goals.py                 the goals and the depth-keeping grid
  sea_goals.py --docs          also docs/results/sea.md
  sea_goals.py --json F        every run's figures
  sea_goals.py --no-grid       the nav_waves runs only (half a minute)

**nav_waves** (5 m, sea state 4, 2 m/s, 300 s; the plant feels the waves, the pressure sensor reads
them): both depth controllers, head and following seas, with the wave filter (the estimator's
wave-pressure states and the controllers' wave separator, :mod:`infante_nav.wave_separation`) and
without it. Per run: the estimate's depth error over the raw pressure depth's, the fins' activity
above 0.4 rad/s (the first-order waves' band: the depth loops cross over below it), the
low-frequency depth error (the true depth averaged over 30 s, against the setpoint), whether the
vehicle stayed inside its envelope.

**The grid**: depth keeping at 3, 5 and 10 m in sea states 3, 4 and 5, head, beam and following
seas, at 1.0 and 2.5 m/s, each controller with the wave filter (108 runs of 200 s).

Exit 1 when a goal is missed, 2 on bad arguments.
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

#: (label, the waves' direction [rad]: where they go; the vehicle heads north)
SEAS = (("head seas", math.pi), ("beam seas", math.pi / 2), ("following seas", 0.0))
SETTLE_S = 30.0  # the filter's start left out
WAVE_BAND_RAD_S = 0.4  # the fins' activity above it is the waves'
GRID_DEPTHS_M = (3.0, 5.0, 10.0)
GRID_SEA_STATES = ("ss3", "ss4", "ss5")
GRID_SPEEDS_MPS = (1.0, 2.5)
#: a run whose low-frequency depth error exceeds this [m RMS] has strayed: not kept, though inside its envelope
STRAY_M = 2.0
CONTROLLERS = ("mpc", "gs")


@dataclasses.dataclass(frozen=True)
class Job:
    """One run: the sea, the vehicle's depth and speed, the controller, the wave filter, the duration."""

    sea: str
    direction_rad: float
    sea_state: str
    depth_m: float
    speed_mps: float
    controller: str
    wave_filter: bool
    duration_s: float


def fins_above(command: dict, band_rad_s: float, keep) -> dict:
    """Each plane's command RMS [rad] above ``band_rad_s`` (Welch's estimate, the samples in ``keep``)."""
    import numpy as np
    from scipy.signal import welch

    dt = float(np.median(np.diff(command["t"])))
    out = {}
    for fin in ("bow", "stern"):
        f, p = welch(command[fin][keep], fs=1.0 / dt, nperseg=min(512, int(keep.sum())))
        band = 2.0 * math.pi * f > band_rad_s
        out[fin] = float(math.sqrt(np.trapezoid(p[band], f[band])))
    return out


def one(job: Job) -> dict:
    """One run of ``nav_waves`` changed as ``job`` says -> its figures."""
    import numpy as np

    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario

    base = load_scenario("nav_waves")
    guidance = dict(base.guidance, depth_m=job.depth_m, speed_mps=job.speed_mps)
    scenario = dataclasses.replace(
        base, duration_s=job.duration_s, guidance=guidance,
        initial=dict(base.initial, depth_m=job.depth_m, speed_mps=job.speed_mps),
        waves=dict(base.waves, sea_state=job.sea_state, direction_rad=job.direction_rad, wave_filter=job.wave_filter))
    start = time.perf_counter()
    row = dict(dataclasses.asdict(job))
    try:
        out = run_scenario_core(scenario, job.controller)
    except ValueError as exc:  # the loop gave out (a measurement no controller takes): the vehicle is lost
        return dict(row, lost=" ".join(str(exc).split())[:160], wall_s=time.perf_counter() - start)
    e, cmd, odo = out["estimate"], out["command"], out["odometry"]
    keep = e["t"] > SETTLE_S
    raw = float(np.sqrt(np.nanmean((e["pressure_depth"] - e["true_z"])[keep] ** 2)))
    est = float(np.sqrt(np.mean((e["z"] - e["true_z"])[keep] ** 2)))
    fins = fins_above(cmd, WAVE_BAND_RAD_S, cmd["t"] > SETTLE_S)
    window = int(round(30.0 / float(np.median(np.diff(odo["t"])))))
    slow = np.convolve(odo["z"], np.ones(window) / window, mode="valid")  # centred 30 s means
    centres = odo["t"][window // 2: window // 2 + len(slow)]
    late = centres > SETTLE_S
    low_frequency = float(np.sqrt(np.mean((slow[late] - job.depth_m) ** 2)))
    lost = out["metrics"].get("lost", "")
    if not lost and low_frequency > STRAY_M:
        lost = f"strayed: the low-frequency depth error {low_frequency:.1f} m RMS (bound {STRAY_M:g} m)"
    return dict(row, lost=lost, raw_depth_error_rms_m=raw, estimate_depth_error_rms_m=est,
                ratio=est / raw, nees_mean=out["navigation"]["nees_mean"], bow_wave_band_rad=fins["bow"],
                stern_wave_band_rad=fins["stern"],
                low_frequency_depth_error_rms_m=low_frequency,
                true_depth_min_m=float(odo["z"][odo["t"] > SETTLE_S].min()),
                true_depth_error_rms_m=float(np.sqrt(np.mean((odo["z"][odo["t"] > SETTLE_S] - job.depth_m) ** 2))),
                wall_s=time.perf_counter() - start)


def nav_waves_goals(rows: list[dict]) -> list[tuple]:
    by = {(r["sea"], r["controller"], r["wave_filter"]): r for r in rows}
    goals = []
    for label in ("head seas", "following seas"):
        for c in CONTROLLERS:
            on, off = by[(label, c, True)], by[(label, c, False)]
            if on["lost"] or off["lost"]:
                goals.append((f"{label}, {c}: a run lost the vehicle (with the wave filter: {on['lost'] or 'kept'}; "
                              f"without: {off['lost'] or 'kept'})", "lost", "kept", False))
                continue
            goals.append((f"{label}, {c}: the estimate's depth error RMS over the raw pressure depth's "
                          f"({on['estimate_depth_error_rms_m']:.3f} of {on['raw_depth_error_rms_m']:.3f} m; "
                          f"mean NEES {on['nees_mean']:.1f}; without the wave filter: ratio {off['ratio']:.3f}, "
                          f"mean NEES {off['nees_mean']:.1f})", on["ratio"], "<= 1/3", on["ratio"] <= 1.0 / 3.0))
            total_on = math.hypot(on["bow_wave_band_rad"], on["stern_wave_band_rad"])
            total_off = math.hypot(off["bow_wave_band_rad"], off["stern_wave_band_rad"])
            goals.append((f"{label}, {c}: the fins' activity above {WAVE_BAND_RAD_S} rad/s with the wave filter "
                          f"over without (bow {on['bow_wave_band_rad']:.3f} of {off['bow_wave_band_rad']:.3f}, stern "
                          f"{on['stern_wave_band_rad']:.3f} of {off['stern_wave_band_rad']:.3f} rad RMS; the "
                          f"low-frequency depth error {on['low_frequency_depth_error_rms_m']:.3f} against "
                          f"{off['low_frequency_depth_error_rms_m']:.3f} m, the true depth's "
                          f"{on['true_depth_error_rms_m']:.3f} against {off['true_depth_error_rms_m']:.3f} m)",
                          total_on / total_off, "(reported)", True))
    return goals


def grid_table(rows: list[dict]) -> tuple[str, list[tuple]]:
    """The grid as a Markdown table (one line per controller, depth and sea state) and its goals."""
    from _results import markdown_table

    lines, goals = [], []
    for c in CONTROLLERS:
        for depth in GRID_DEPTHS_M:
            for ss in GRID_SEA_STATES:
                cell = [r for r in rows if (r["controller"], r["depth_m"], r["sea_state"]) == (c, depth, ss)]
                kept = [r for r in cell if not r["lost"]]
                lost = [f"{r['sea'].split()[0]} {r['speed_mps']:g} m/s" for r in cell if r["lost"]]
                worst = max((r["low_frequency_depth_error_rms_m"] for r in kept), default=math.nan)
                shallowest = min((r["true_depth_min_m"] for r in kept), default=math.nan)
                fins = max((math.hypot(r["bow_wave_band_rad"], r["stern_wave_band_rad"]) for r in kept),
                           default=math.nan)
                lines.append([c, f"{depth:g}", ss, f"{len(kept)}/{len(cell)}", ", ".join(lost) or "",
                              f"{worst:.3f}", f"{shallowest:.2f}", f"{fins:.3f}"])
        deep = [r for r in rows if r["controller"] == c and r["depth_m"] == max(GRID_DEPTHS_M)]
        kept_deep = sum(1 for r in deep if not r["lost"])
        goals.append((f"grid, {c}: the runs at {max(GRID_DEPTHS_M):g} m that kept the vehicle (sea states "
                      f"{', '.join(GRID_SEA_STATES)}; head, beam and following; "
                      f"{', '.join(f'{s:g}' for s in GRID_SPEEDS_MPS)} m/s)", f"{kept_deep}/{len(deep)}",
                      "all", kept_deep == len(deep)))
        everywhere = [r for r in rows if r["controller"] == c]
        kept_all = sum(1 for r in everywhere if not r["lost"])
        goals.append((f"grid, {c}: all the runs that kept the vehicle (3, 5 and 10 m)", f"{kept_all}/{len(everywhere)}",
                       "(reported)", True))
    header = ["controller", "depth [m]", "sea state", "kept", "lost (sea, speed)", "low-frequency depth error RMS, "
              "worst kept [m]", "true depth, shallowest [m]", f"fins above {WAVE_BAND_RAD_S} rad/s, worst [rad RMS]"]
    return markdown_table(header, lines), goals


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", type=Path, help="write every run's figures here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/sea.md")
    parser.add_argument("--no-grid", action="store_true", help="only the nav_waves runs")
    args = parser.parse_args(argv)
    problem = output_file_problem(str(args.json) if args.json is not None else None, "--json")
    if problem:
        print(f"sea_goals.py: {problem}", file=sys.stderr)
        return 2
    waves_jobs = [Job(label, direction, "ss4", 5.0, 2.0, c, wf, 300.0) for label, direction in SEAS
                  if label != "beam seas" for c in CONTROLLERS for wf in (True, False)]
    grid_jobs = [] if args.no_grid else [
        Job(label, direction, ss, depth, speed, c, True, 200.0) for c in CONTROLLERS for depth in GRID_DEPTHS_M
        for ss in GRID_SEA_STATES for label, direction in SEAS for speed in GRID_SPEEDS_MPS]
    start = time.perf_counter()
    with process_pool(2) as pool:
        rows = list(pool.map(one, waves_jobs + grid_jobs))
    wall = time.perf_counter() - start
    waves_rows, grid_rows = rows[:len(waves_jobs)], rows[len(waves_jobs):]
    goals = nav_waves_goals(waves_rows)
    table = ""
    if grid_rows:
        table, grid_goals = grid_table(grid_rows)
        goals += grid_goals
    from _results import goals_json, goals_table, print_goals, write_results

    print_goals(f"sea goals: {len(rows)} runs on the pure core in {wall:.0f} s", goals)
    if table:
        print(table)
    if args.json:
        goals_json(args.json, goals, rows)
    if args.docs:

        body = (f"{len(rows)} runs on the pure core in {wall:.0f} s. The plant feels the waves (their flow "
                "and first-order loads, `infante_sim/wave_loads.py`) and the pressure sensor reads them. "
                "`nav_waves`: 5 m, sea state 4, 2 m/s, 300 s, each depth controller with the wave filter (the "
                "estimator's wave-pressure states and the controllers' wave separator) and without it. The "
                f"fins' activity is their command's RMS above {WAVE_BAND_RAD_S} rad/s (Welch); the "
                "low-frequency depth error, the true depth's 30 s means against the setpoint. A lost vehicle "
                "is one that left the scenario's envelope (pitch beyond 1 rad, 1 m above the surface, below "
                f"the depth rating), whose loop gave out, or that strayed (a low-frequency depth error over "
                f"{STRAY_M:g} m RMS).\n\n" + goals_table(goals))
        if table:
            body += ("\n\n## Depth keeping in waves (with the wave filter, 200 s per run)\n\n"
                     "Per controller, depth and sea state: six runs (head, beam and following seas at "
                     f"{' and '.join(f'{s:g}' for s in GRID_SPEEDS_MPS)} m/s).\n\n" + table)
        print(f"wrote {write_results('sea.md', 'Sea goals (issue 44)', 'scripts/sea_goals.py --docs', body)}")
    return 0 if all(g[3] for g in goals) else 1


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
