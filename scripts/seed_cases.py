#!/usr/bin/env python3
"""The seed's cases and the stack's own on the nonlinear plant (pure core), as a table.

  seed_cases.py                 the table
  seed_cases.py --docs          also docs/results/seed_cases.md
  seed_cases.py --json F        the figures

The cases: the seed's 8 m depth pulse (Figs. 8-11) with the MPC's tuned and seed presets and the
gain-scheduled controller; its 200 m dive (Fig. 12) with both; depth changes while the speed ramps
1.0 -> 2.5 m/s; the turning circle under fixed thrust and rudder (Fig. 7); the demo's circle with
depth steps; the upset sweep (bow or stern held off for 0.5-2 s). Each on the nonlinear plant,
noise-free, deterministic.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, exit_with, output_file_problem  # noqa: E402

#: (label, scenario, controller, MPC preset or None)
CASES = (
    ("8 m pulse at 10 s, period 100 s, 2 m/s (seed Figs. 8-11)", "seed_mpc_pulse", "mpc", "tuned"),
    ("8 m pulse (seed Figs. 8-11)", "seed_mpc_pulse", "mpc", "seed"),
    ("8 m pulse (seed Figs. 8-11)", "seed_mpc_pulse", "gs", None),
    ("200 m dive at 2 m/s (seed Fig. 12)", "seed_gs_dive_200m", "gs", None),
    ("200 m dive at 2 m/s (seed Fig. 12)", "seed_gs_dive_200m", "mpc", "tuned"),
    ("depth changes while the speed ramps 1.0 -> 2.5 m/s", "speed_schedule", "gs", None),
    ("depth changes while the speed ramps 1.0 -> 2.5 m/s", "speed_schedule", "mpc", "tuned"),
    ("the demo: 100 m circle, depth 10 -> 20 -> 15 -> 25 m", "circle_depth", "mpc", "tuned"),
    ("the demo: 100 m circle, depth 10 -> 20 -> 15 -> 25 m", "circle_depth", "gs", None),
)
COLUMNS = (("depth_overshoot_pct", "overshoot [%]", "{:.2f}"), ("settling_time_s", "settling 2 % [s]", "{:.1f}"),
           ("steady_state_error_m", "steady error [m]", "{:.3f}"), ("depth_min_m", "depth min [m]", "{:.2f}"),
           ("depth_max_m", "depth max [m]", "{:.2f}"), ("pitch_max_abs_rad", "max pitch [rad]", "{:.3f}"),
           ("bow_saturation_time_s", "bow saturated [s]", "{:.1f}"),
           ("cross_track_rms_steady_m", "cross-track RMS, steady [m]", "{:.3f}"),
           ("fallback_steps", "QP fallbacks", "{:.0f}"))


def _fmt(value, fmt: str) -> str:
    import math

    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return fmt.format(value)


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", help="write the figures here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/seed_cases.md")
    args = parser.parse_args(argv)
    if problem := output_file_problem(args.json, "--json"):
        print(f"seed_cases.py: {problem}", file=sys.stderr)
        return 2
    import numpy as np

    from infante_missions.campaign import run_scenario_core
    from infante_missions.scenario import load_scenario
    from infante_sim.turning import sensitivity

    rows, figures = [], []
    for label, name, controller, preset in CASES:
        scenario = load_scenario(name)
        if preset is not None:
            scenario = dataclasses.replace(scenario, mpc={**scenario.mpc, "preset": preset})
        out = run_scenario_core(scenario, controller)
        m = dict(out["metrics"])
        z = np.asarray(out["odometry"]["z"])
        m["depth_min_m"], m["depth_max_m"] = float(z.min()), float(z.max())
        who = f"MPC `{preset}`" if controller == "mpc" else "gain-scheduled"
        rows.append([label, who] + [_fmt(m.get(key), fmt) for key, _, fmt in COLUMNS])
        figures.append({"case": label, "scenario": name, "controller": controller, "preset": preset,
                        **{key: m.get(key) for key, _, _ in COLUMNS}})
        print(f"{label} / {who}: " + ", ".join(f"{h} {_fmt(m.get(k), f)}" for k, h, f in COLUMNS), flush=True)
    from infante_sim.params import load_parameters

    turning = [dataclasses.asdict(r) for r in sensitivity(load_parameters(), 0.2)]
    nominal = turning[0]  # "as modelled"
    print(f"turning circle, rudder 0.2 rad, fixed thrust (seed Fig. 7): {nominal['diameter_m']:.1f} m")
    if args.json:
        Path(args.json).write_text(json.dumps({"cases": figures, "turning": turning}, indent=1) + "\n")
    if args.docs:
        from _results import markdown_table, write_results

        body = ("Each case on the nonlinear plant, noise-free, on the pure core (the ROS stack flies the same "
                "core: `tests/test_nav_stack.py`, `tests/test_missions.py`). A `-` is a figure the case does "
                "not have (no step, no path).\n\n")
        body += markdown_table(["case", "controller"] + [h for _, h, _ in COLUMNS], rows)
        body += ("\n\nThe turning circle under the 2 m/s trim thrust and a rudder of 0.2 rad (seed Fig. 7): "
                 f"{nominal['diameter_m']:.1f} m in diameter; how much each assumed horizontal coefficient "
                 "moves it:\n\n")
        body += markdown_table(["case", "coefficient", "diameter [m]"],
                               [[r["case"], r.get("coefficient", ""), f"{r['diameter_m']:.1f}"] for r in turning])
        print(f"wrote {write_results('seed_cases.md', 'The seed cases', 'scripts/seed_cases.py --docs', body)}")
    return 0


if __name__ == "__main__":
    exit_with(main)
