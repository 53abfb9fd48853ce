#!/usr/bin/env python3
"""Issue 42's goals, measured: the Lyapunov/backstepping path follower beside ALOS, in the same run.

Every row flies the pure core (the simulator, the autopilot and the guidance in one loop, as
the campaigns do) with ``guidance_law: lyapunov`` and with ALOS on the same scenario, and
prints the figure, ALOS's and the goal:

  circle     the 100 m circle with the campaigns' sensor noise, both depth controllers
  converge   from 100 m off the circle with the heading 180 deg wrong: time to 1 m and to 0.1 m,
             overshoot, the heading turned before 1 m (a loop turns more than 2 pi)
  lawnmower  the lawnmower's 50 m corners: how far past each new segment's line
  along      the virtual target's along-track error after the first lap
  coeffs     the plant's Y_uv, N_uv, N_ur, Y_dr, N_dr each 30 % off (both signs), the follower told
             the nominal ones: steady cross-track against the nominal run, with and without
             adaptation; every adapted coefficient inside its box
  current    a 0.3 m/s current from 8 directions
  surge      the speed ramped 1.0 -> 2.5 m/s on the circle: surge RMS after the transient
  estimated  the lawnmower flown on the navigation estimate (3 seeds per controller): the true
             cross-track on the lines against the navigation's own cross-track error + 0.1 m
  wide       the `wide` campaign flown with the follower (robustness.py --guidance-law lyapunov)

  follower_goals.py                      # every section but `wide` (about 6 min on 2 cores)
  follower_goals.py circle converge --json f.json
  follower_goals.py wide --wide-runs 100 # 100 runs per scenario and controller

Exit status: 0 when every goal is met, 1 when one is missed, 2 on bad arguments.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, exit_with, number, output_file_problem, process_pool  # noqa: E402
from _results import goals_json, goals_table, print_goals, write_results  # noqa: E402

SECTIONS = ("circle", "converge", "lawnmower", "along", "coeffs", "current", "surge", "estimated", "wide")
CAMPAIGN_NOISE = {"depth_m": 0.02, "attitude_rad": 0.001, "rate_rad_s": 0.001, "velocity_mps": 0.01}
COEFFICIENTS = ("Y_uv", "N_uv", "N_ur", "Y_dr", "N_dr")
LAWS = ("lyapunov", "alos")


# ------------------------------------------------------------------------------------------- one run
def _scenario(job: dict):
    from infante_missions.scenario import load_scenario

    s = load_scenario(job["scenario"])
    guidance = dict(s.guidance, guidance_law=job["law"], **job.get("guidance", {}))
    changes = {k: job[k] for k in ("duration_s", "seed") if k in job}
    if "initial" in job:
        changes["initial"] = dict(s.initial, **job["initial"])
    if "current" in job:
        changes["current"] = dict(s.current, **job["current"])
    if job.get("noise"):
        changes["noise"] = {k: max(v, CAMPAIGN_NOISE[k]) for k, v in s.noise.items()}
    return dataclasses.replace(s, guidance=guidance, **changes)


def one(job: dict) -> dict:
    """One run of ``job`` (scenario, law, controller and what changes): its figures."""
    import numpy as np

    from infante_control.guidance.core import build_guidance
    from infante_missions.campaign import run_scenario_core
    from infante_sim.params import load_parameters

    scenario = _scenario(job)
    plant = load_parameters()
    if "coefficient" in job:
        name, factor = job["coefficient"]
        plant = dataclasses.replace(plant, **{name: getattr(plant, name) * factor})
    guidance = build_guidance(scenario.guidance, plant.depth_rating)  # the follower told the nominal plant
    out = run_scenario_core(scenario, job["controller"], plant=plant, guidance=guidance)
    m, sp, odo = out["metrics"], out["setpoint"], out["odometry"]
    row = dict(job, **{k: m[k] for k in ("cross_track_rms_steady_m", "cross_track_max_steady_m",
                                         "turn_overshoot_max_m", "cross_track_max_legs_m") if k in m})
    t, e = sp["t"], sp["cross_track_error_m"]
    if job.get("measure") == "converge":
        inside = np.abs(e) <= 1.0
        row["t_1m_s"] = _settled_time(t, np.abs(e), 1.0)
        row["t_01m_s"] = _settled_time(t, np.abs(e), 0.1)
        first = int(np.argmax(inside)) if inside.any() else len(e)
        sign0 = math.copysign(1.0, e[0])
        row["overshoot_m"] = max(0.0, float(np.max(-sign0 * e))) if len(e) else math.nan
        psi = np.unwrap(odo["psi"])
        k1 = int(np.searchsorted(odo["t"], t[min(first, len(t) - 1)]))
        row["heading_turned_rad"] = float(np.max(psi[:k1 + 1]) - np.min(psi[:k1 + 1])) if k1 > 0 else 0.0
    if job.get("measure") == "along":
        lap = 2 * math.pi * 100.0
        after = np.abs(sp["along_track_m"]) >= lap
        row["along_error_max_m"] = float(np.max(np.abs(sp["along_track_error_m"][after]))) if after.any() \
            else math.nan
    if job.get("measure") == "surge":
        u = np.interp(t, odo["t"], odo["u"])
        keep = t >= job["settle_s"]
        row["surge_rms_mps"] = float(np.sqrt(np.mean((u[keep] - sp["surge_speed_mps"][keep]) ** 2)))
    if job.get("measure") == "estimated":
        from navigation_goals import _line_rms

        sp["navigation_cross_error_m"] = sp["true_cross_track_m"] - sp["cross_track_error_m"]
        row["true_lines_rms_m"] = _line_rms(out, "true_cross_track_m", scenario.guidance)
        row["navigation_lines_rms_m"] = _line_rms(out, "navigation_cross_error_m", scenario.guidance)
    if guidance.follower is not None:
        a = guidance.follower.adapted
        row["adapted"] = {k: (v.value, v.low, v.high) for k, v in a.items()}
        row["adapted_inside"] = all(v.low <= v.value <= v.high for v in a.values())
    return row


def _settled_time(t, err, bound: float) -> float:
    """The first time after which ``err`` stays within ``bound`` (NaN when it never does)."""
    import numpy as np

    outside = np.nonzero(err > bound)[0]
    if not len(outside):
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else math.nan


# ------------------------------------------------------------------------------------------- the plan
def jobs_of(section: str) -> list[dict]:
    both = ("mpc", "gs")
    if section == "circle":
        return [{"section": section, "scenario": "circle_depth", "law": law, "controller": c, "noise": True}
                for law in LAWS for c in both]
    if section == "converge":  # the circle's centre moved so that the vehicle starts 100 m outside it, facing away
        return [{"section": section, "scenario": "circle_depth", "law": law, "controller": "mpc", "duration_s": 300.0,
                 "guidance": {"circle_center_east_m": 200.0, "depth_profile": "constant"},
                 "initial": {"heading_rad": math.pi}, "measure": "converge"} for law in LAWS]
    if section == "lawnmower":
        return [{"section": section, "scenario": "lawnmower", "law": law, "controller": c}
                for law in ("lyapunov", "alos", "los") for c in both]
    if section == "along":
        return [{"section": section, "scenario": "circle_depth", "law": "lyapunov", "controller": c, "noise": True,
                 "measure": "along"} for c in both]
    if section == "coeffs":
        out = [{"section": section, "scenario": "circle_depth", "law": "lyapunov", "controller": "mpc",
                "guidance": {"follower_adaptation_rate": rate}, "tag": f"nominal rate {rate:g}"} for rate in (1.0, 0.0)]
        out += [{"section": section, "scenario": "circle_depth", "law": "lyapunov", "controller": "mpc",
                 "coefficient": (name, factor), "guidance": {"follower_adaptation_rate": rate},
                 "tag": f"{name} x{factor:g} rate {rate:g}"}
                for name in COEFFICIENTS for factor in (0.7, 1.3) for rate in (1.0, 0.0)]
        return out
    if section == "current":
        return [{"section": section, "scenario": "circle_current", "law": law, "controller": "mpc",
                 "current": {"north_mps": round(0.3 * math.cos(math.radians(d)), 6),
                             "east_mps": round(0.3 * math.sin(math.radians(d)), 6)}, "tag": f"towards {d} deg"}
                for d in range(0, 360, 45) for law in LAWS]
    if section == "surge":
        return [{"section": section, "scenario": "circle_depth", "law": law, "controller": c, "duration_s": 400.0,
                 "initial": {"speed_mps": 1.0},
                 "guidance": {"speed_mps": 1.0, "speed_final_mps": 2.5, "speed_ramp_start_s": 20.0,
                              "speed_ramp_end_s": 170.0}, "measure": "surge", "settle_s": 40.0}
                for law in LAWS for c in both]
    if section == "estimated":
        return [{"section": section, "scenario": "nav_lawnmower", "law": "lyapunov", "controller": c, "seed": s,
                 "measure": "estimated"} for c in both for s in range(3)]
    return []


# ------------------------------------------------------------------------------------------- the verdicts
def goals_of(section: str, rows: list[dict]) -> list[tuple]:
    def pick(**kw):
        return [r for r in rows if all(r.get(k) == v for k, v in kw.items())]

    def fig(r, k):
        return r.get(k, math.nan)

    out = []
    if section == "circle":
        for c in ("mpc", "gs"):
            ly, al = fig(pick(law="lyapunov", controller=c)[0], "cross_track_rms_steady_m"), \
                fig(pick(law="alos", controller=c)[0], "cross_track_rms_steady_m")
            out.append((f"circle, noise, {c}: steady cross-track RMS [m]", f"{ly:.4f}", f"<= ALOS {al:.4f}", ly <= al))
    elif section == "converge":
        ly, al = pick(law="lyapunov")[0], pick(law="alos")[0]
        for k, label in (("t_1m_s", "to 1 m"), ("t_01m_s", "to 0.1 m")):
            ok = fig(ly, k) <= 1.1 * fig(al, k)
            out.append((f"100 m off, 180 deg wrong: time {label} [s]", f"{fig(ly, k):.1f}",
                        f"<= 1.1 x ALOS {fig(al, k):.1f}", ok))
        out.append(("100 m off: overshoot past the path [m]", f"{fig(ly, 'overshoot_m'):.3f}",
                    f"<= 1 (ALOS {fig(al, 'overshoot_m'):.3f})", fig(ly, "overshoot_m") <= 1.0))
        out.append(("100 m off: heading turned before 1 m [rad]", f"{fig(ly, 'heading_turned_rad'):.2f}",
                    f"< 2 pi, no loop (ALOS {fig(al, 'heading_turned_rad'):.2f})",
                    fig(ly, "heading_turned_rad") < 2 * math.pi))
    elif section == "lawnmower":
        for c in ("mpc", "gs"):
            ly = fig(pick(law="lyapunov", controller=c)[0], "turn_overshoot_max_m")
            al = fig(pick(law="alos", controller=c)[0], "turn_overshoot_max_m")
            lo = fig(pick(law="los", controller=c)[0], "turn_overshoot_max_m")
            out.append((f"lawnmower, {c}: overshoot past a new segment [m]", f"{ly:.3f}",
                        f"<= 0.3 (ALOS {al:.3f}, LOS {lo:.3f})", ly <= 0.3))
    elif section == "along":
        for r in rows:
            v = fig(r, "along_error_max_m")
            out.append((f"circle, noise, {r['controller']}: virtual target's along-track error after a lap [m]",
                        f"{v:.4f}", "<= 0.1", v <= 0.1))
    elif section == "coeffs":
        nominal = fig(pick(tag="nominal rate 1")[0], "cross_track_rms_steady_m")
        adapted = [r for r in rows if "coefficient" in r and r["guidance"]["follower_adaptation_rate"] == 1.0]
        fixed = [r for r in rows if "coefficient" in r and r["guidance"]["follower_adaptation_rate"] == 0.0]
        worst = max(adapted, key=lambda r: fig(r, "cross_track_rms_steady_m"))
        worst_fixed = max(fixed, key=lambda r: fig(r, "cross_track_rms_steady_m"))
        ratio = fig(worst, "cross_track_rms_steady_m") / nominal
        out.append(("coefficients 30 % off, adapted: worst steady cross-track / nominal", f"{ratio:.2f}",
                    f"<= 2 (worst {worst['tag']}; nominal {nominal:.4f} m; without adaptation "
                    f"{fig(worst_fixed, 'cross_track_rms_steady_m') / nominal:.2f}, {worst_fixed['tag']})", ratio <= 2))
        inside = sum(bool(r.get("adapted_inside")) for r in rows)
        out.append(("coefficients 30 % off: runs whose adapted coefficients stayed in their box", str(inside),
                    str(len(rows)), inside == len(rows)))
    elif section == "current":
        ly = [r for r in rows if r["law"] == "lyapunov"]
        worst = max(ly, key=lambda r: fig(r, "cross_track_rms_steady_m"))
        al = max((r for r in rows if r["law"] == "alos"), key=lambda r: fig(r, "cross_track_rms_steady_m"))
        v = fig(worst, "cross_track_rms_steady_m")
        out.append(("0.3 m/s current, 8 directions: worst steady cross-track RMS [m]", f"{v:.4f}",
                    f"<= 0.05 ({worst['tag']}; ALOS's worst {fig(al, 'cross_track_rms_steady_m'):.4f})", v <= 0.05))
    elif section == "surge":
        for c in ("mpc", "gs"):
            ly, al = fig(pick(law="lyapunov", controller=c)[0], "surge_rms_mps"), \
                fig(pick(law="alos", controller=c)[0], "surge_rms_mps")
            out.append((f"speed ramp 1.0 -> 2.5 m/s, {c}: surge RMS after 40 s [m/s]", f"{ly:.4f}",
                        f"<= 0.05 (the autopilot's PI loop {al:.4f})", ly <= 0.05))
    elif section == "estimated":
        for c in ("mpc", "gs"):
            rs = pick(controller=c)
            worst = max(r["true_lines_rms_m"] - r["navigation_lines_rms_m"] for r in rs)
            out.append((f"lawnmower on the estimate, {c}: worst (true - navigation) cross-track RMS on the lines [m]",
                        f"{worst:.4f}", f"<= 0.1 ({len(rs)} seeds)", worst <= 0.1))
    return out


def run_wide(runs: int, workers: int) -> tuple[list[dict], list[tuple]]:
    """The `wide` campaign with the follower, through robustness.py (its Wilson intervals)."""
    with tempfile.TemporaryDirectory(prefix="infante-follower-wide-") as tmp:
        summary = Path(tmp) / "wide.json"
        cmd = [sys.executable, str(Path(__file__).resolve().parent / "robustness.py"), "wide", "--runs", str(runs),
               "--guidance-law", "lyapunov", "--workers", str(workers), "--no-report", "--no-progress",
               "--out", str(Path(tmp) / "out"), "--json", str(summary)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode not in (0, 4) or not summary.is_file():
            last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
            return [], [("wide campaign with the follower", "did not run", last, False)]
        s = json.loads(summary.read_text(encoding="utf-8"))
    goals = []
    for c in ("mpc", "gs"):
        rate = s.get(f"mc_success_{c}", math.nan)
        low, high = s.get(f"mc_success_ci95_{c}", [math.nan, math.nan])
        goals.append((f"wide campaign with the follower, {c}: success", f"{100 * rate:.2f} %",
                      f">= 99 % (Wilson 95 % {100 * low:.2f}-{100 * high:.2f} %; {s.get('mc_runs', '?')} runs of each "
                      "scenario, mc_depth_step and mc_circle, the campaign's own criteria)",
                      rate >= 0.99))
    return [s], goals


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sections", nargs="*", help=f"some of {', '.join(SECTIONS)} (default: all but wide)")
    parser.add_argument("--workers", type=number(1, 64, integer=True), default=2)
    parser.add_argument("--wide-runs", type=number(1, 100_000, integer=True), default=100,
                        help="runs per scenario and controller of the wide campaign (default 100)")
    parser.add_argument("--json", type=Path, help="write every run's figures and the goals here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/follower.md")
    args = parser.parse_args(argv)
    sections = args.sections or [s for s in SECTIONS if s != "wide"]
    for s in sections:
        if s not in SECTIONS:
            parser.error(f"section {s!r} is not one of {SECTIONS}")
    problem = output_file_problem(str(args.json) if args.json is not None else None, "--json")
    if problem:
        print(f"follower_goals.py: {problem}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    plan = [(s, j) for s in sections if s != "wide" for j in jobs_of(s)]
    results: dict[str, list] = {s: [] for s in sections}
    with process_pool(args.workers) as pool:
        for (section, _), row in zip(plan, pool.map(one, [j for _, j in plan])):
            results[section].append(row)
    goals = []
    for s in sections:
        if s == "wide":
            results[s], g = run_wide(args.wide_runs, args.workers)
        else:
            g = goals_of(s, results[s])
        goals += g
    print_goals("issue 42's goals (the Lyapunov follower; ALOS in the same run):", goals)
    print(f"{time.perf_counter() - start:.0f} s")
    if args.json:
        goals_json(args.json, goals, results)
        print(f"wrote {args.json}")
    if args.docs:
        body = goals_table(goals)
        page = write_results("follower.md", "The Lyapunov path follower against ALOS",
                             "scripts/follower_goals.py --docs", body)
        print(f"wrote {page}")
    return 0 if all(g[3] for g in goals) else 1


if __name__ == "__main__":
    exit_with(main)
