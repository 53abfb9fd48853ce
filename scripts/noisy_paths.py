#!/usr/bin/env python3
"""The path table flown as a user flies it: every path scenario, every law, both controllers, with noise.

Each path scenario (circle_depth, circle_current, lawnmower, waypoints, helix) is flown on the
pure core (the same closed loop as the stack's lockstep run) with the Monte Carlo campaigns'
sensor noise (depth 0.02 m, attitude 0.001 rad, rates 0.001 rad/s, velocity 0.01 m/s; a
scenario's own noise, where larger, is kept), by LOS, ILOS, ALOS and the Lyapunov follower (which
rounds sharp corners at the turning radius: on `waypoints` it flies 30 m arcs), with the MPC and the
gain-scheduled controller; and, for comparison, noise-free. It prints the cross-track figures
each path is judged by and writes them as JSON.

  noisy_paths.py                                  # every path, every law, both controllers
  noisy_paths.py --scenarios circle_depth --laws alos --json paths.json
  noisy_paths.py --crab-bandwidth 0               # the raw crab angle (no filter), as before

Exit status: 0 when every run flew, 3 when one diverged, 2 on bad arguments.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, exit_with, number, output_file_problem  # noqa: E402
from infante_core.errors import InfanteError  # noqa: E402

PATH_SCENARIOS = ("circle_depth", "circle_current", "lawnmower", "waypoints", "helix")
#: The campaigns' sensor noise (config/campaigns/default.yaml and wide.yaml).
CAMPAIGN_NOISE = {"depth_m": 0.02, "attitude_rad": 0.001, "rate_rad_s": 0.001, "velocity_mps": 0.01}
#: The figures printed, per kind of path: steady cross-track on closed paths, the legs' on waypoint paths.
FIGURES = ("cross_track_rms_steady_m", "cross_track_max_steady_m", "cross_track_max_legs_m", "turn_overshoot_max_m")


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenarios", nargs="+", default=list(PATH_SCENARIOS), help="path scenarios to fly")
    parser.add_argument("--laws", nargs="+", default=["los", "ilos", "alos", "lyapunov"],
                        help="guidance laws (default all four)")
    parser.add_argument("--controllers", nargs="+", default=["mpc", "gs"], help="controllers")
    parser.add_argument("--crab-bandwidth", type=number(0.0, 10.0, unit="rad/s"), default=None,
                        help="crab filter bandwidth [rad/s] (default: the scenario's, 0.2; 0: the raw crab)")
    parser.add_argument("--no-clean", action="store_true", help="skip the noise-free runs")
    parser.add_argument("--json", help="write the figures here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/paths.md")
    args = parser.parse_args(argv)
    if problem := output_file_problem(args.json, "--json"):
        print(f"noisy_paths.py: {problem}", file=sys.stderr)
        return 2
    for c in args.controllers:
        if c not in ("mpc", "gs"):
            parser.error(f"--controllers: {c!r} is not 'mpc' or 'gs'")
    from infante_control.guidance.laws import GUIDANCE_LAWS

    for law in args.laws:  # every flag checked before the first run
        if law not in GUIDANCE_LAWS:
            parser.error(f"--laws: {law!r} is not one of {GUIDANCE_LAWS}")

    from infante_control.guidance.core import GUIDANCE_LAWS  # noqa: F811 (the same tuple)
    from infante_control.guidance.settings import GuidanceConfigError
    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario
    from infante_sim.simulator import SimulationDiverged

    try:
        scenarios = {name: load_scenario(name) for name in args.scenarios}
    except (OSError, InfanteError) as exc:
        print(f"noisy_paths.py: --scenarios: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    out: dict = {}
    lost = 0
    start = time.perf_counter()
    for name, scenario in scenarios.items():
        for noisy in ((True,) if args.no_clean else (False, True)):
            noise = {k: max(v, CAMPAIGN_NOISE[k]) if noisy else 0.0 for k, v in scenario.noise.items()}
            for law in args.laws:
                guidance = dict(scenario.guidance, guidance_law=law)
                if args.crab_bandwidth is not None:
                    guidance["crab_filter_bandwidth_rad_s"] = args.crab_bandwidth
                variant = dataclasses.replace(scenario, noise=noise, guidance=guidance)
                for controller in args.controllers:
                    try:
                        m = run_scenario_core(variant, controller)["metrics"]
                        row = {k: m.get(k) for k in FIGURES if m.get(k) is not None}
                    except GuidanceConfigError as exc:  # a law this path cannot take (sharp corners): said, not lost
                        row = {"not flown": " ".join(str(exc).split())}
                    except (SimulationDiverged, InfanteError) as exc:
                        row, lost = {"diverged": " ".join(str(exc).split())}, lost + 1
                    out.setdefault(name, {}).setdefault("noise" if noisy else "clean", {}).setdefault(
                        law, {})[controller] = row
                    shown = ", ".join(f"{k} {v:.4f}" for k, v in row.items() if isinstance(v, float)) or row
                    print(f"{name:15s} {'noise' if noisy else 'clean':5s} {law:4s} {controller:3s} {shown}",
                          flush=True)
    print(f"{time.perf_counter() - start:.0f} s")
    if args.json:
        Path(args.json).write_text(json.dumps({"noise": CAMPAIGN_NOISE, "paths": out}, indent=1) + "\n",
                                   encoding="utf-8")
        print(f"wrote {args.json}")
    if args.docs:
        print(f"wrote {write_paths_page(out, args)}")
    return 3 if lost else 0


def write_paths_page(out: dict, args) -> Path:
    """docs/results/paths.md: per path and figure, each law's MPC / GS figures with noise (noise-free in brackets)."""
    from _results import markdown_table, write_results

    labels = {"cross_track_rms_steady_m": "steady cross-track RMS [m]",
              "cross_track_max_steady_m": "steady cross-track max [m]",
              "cross_track_max_legs_m": "cross-track on the legs after 30 s, max [m]",
              "turn_overshoot_max_m": "overshoot past a new leg after a turn [m]"}

    def cell(runs: dict, figure: str) -> str:
        if all("not flown" in runs.get(c, {}) for c in args.controllers):
            return "not flown (sharp corners)"
        values = [runs.get(c, {}).get(figure) for c in args.controllers]
        return " / ".join("-" if v is None else f"{v:.3f}" for v in values)

    rows = []
    for name, kinds in out.items():
        for figure, label in labels.items():
            noisy = kinds.get("noise", {})
            if not any(figure in noisy.get(law, {}).get(c, {}) for law in args.laws for c in args.controllers):
                continue
            row = [f"`{name}`: {label}"]
            for law in args.laws:
                text = cell(noisy.get(law, {}), figure)
                if "clean" in kinds:
                    text += f" ({cell(kinds['clean'].get(law, {}), figure)})"
                row.append(text)
            rows.append(row)
    body = (f"Every path with each guidance law, {' / '.join(args.controllers)}, with the Monte Carlo campaigns' "
            f"sensor noise (depth {CAMPAIGN_NOISE['depth_m']} m, attitude {CAMPAIGN_NOISE['attitude_rad']} rad, rates "
            f"{CAMPAIGN_NOISE['rate_rad_s']} rad/s, velocity {CAMPAIGN_NOISE['velocity_mps']} m/s), noise-free in "
            "brackets; the pure core, the nonlinear plant.\n\n"
            + markdown_table(["path, figure", *args.laws], rows))
    return write_results("paths.md", "Paths and guidance laws", "scripts/noisy_paths.py --docs", body)


if __name__ == "__main__":
    exit_with(main)
