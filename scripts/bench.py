#!/usr/bin/env python3
"""Benchmarks of the INFANTE stack. Figures are printed; --json FILE writes them too.

  bench.py model   model_steps_per_s (the compiled RK4 step at 0.01 s, arrays in and out),
                   model_steps_per_s_python (the Python reference, lists), model_speedup_vs_python (same
                   run), and _in_simulator: the compiled step as Simulator.step calls it (the state a list,
                   converted each step), model_steps_per_s_in_waves and model_waves_over_flat
                   (Simulator.step in sea state 4, the waves' loads on 16 strips every step, over a flat
                   sea's, same run),
                   model_compile_s (first call in a fresh process with an empty numba cache: the
                   compilation), model_cache_load_s (first call with the cache: what every later
                   process, a campaign worker, pays), sim_node_rtf (simulator node in lockstep
                   against a fixed-command controller, one process)
  bench.py mpc     mpc_step_us_p50/p99 (tuned autopilot step: both MPC loops, update + solve, over the
                   seed's pulse case on the nonlinear plant), mpc_baseline_ratio (the same vertical QP
                   through cvxpy, per step, over our vertical step; same run), the sparse QP
                   form's and OSQP's step times for comparison (mpc_osqp_*), and each solver's
                   largest first move away from the same QP solved by OSQP to 1e-9
                   (mpc_input_error_vs_exact_qp_rad_max: DAQP, the default; mpc_osqp_...: OSQP at the
                   preset's tolerance)
  bench.py gs      gs_step_us_p50/p99 (scheduled autopilot step), gs_design_s (whole bank design)
  bench.py stack   stack_rtf_mpc, stack_rtf_gs (circle_depth, 300 s, lockstep, recorder on, one
                   process, EventsExecutor; medians of 3 interleaved rounds, each ratio within a
                   round), stack_ceiling_rtf (scripts/bench_ceiling.py: the same exchange with no
                   work, typed messages), stack_efficiency (the MPC stack's RTF / the
                   ceiling's; _gs too), stack_ceiling_raw_rtf and stack_efficiency_vs_raw_ceiling(_gs)
                   (the same ping-pong with the simulator's messages pre-serialized, as the real
                   simulator publishes them), recorder_cpu_ms_per_mission_s (the recorder's callbacks' CPU per second of
                   mission), stack_peak_rss_mb, stack_dropped_messages, and the
                   SingleThreadedExecutor's RTF for comparison
  bench.py recorder  recorder_kb_per_s_zstd<L> and recorder_compress_ms_per_mission_s_zstd<L> for
                   levels 1, 3, 6 and 19 (a 120 s circle_depth bag rewritten at each level)
  bench.py demo    demo_wall_s (make demo's command, timed from outside), demo_stacks_wall_s,
                   demo_report_share (report / stacks, from the run's timing.json),
                   demo_wall_over_stacks
  bench.py campaign  campaign_runs_per_s_1/_2 (the default Monte Carlo campaign, 200 runs, on an
                   embedded dask cluster of 1 and of 2 workers, warmed up), campaign_speedup_2_over_1,
                   campaign_overhead_ms_per_run (elapsed x workers minus the runs' own time, per run),
                   campaign_noop_task_ms (round trip of an empty task), campaign_10000_runs_h (10 000
                   runs at the 2-worker rate, extrapolated), campaign_runs_per_s_2_reference (the same
                   200 runs with INFANTE_PLANT=python: the Python plant and the first closed loop),
                   campaign_speedup_vs_reference
  bench.py all     every section

Absolute times drift on a shared machine; compare ratios taken in one run.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ArgumentParser, configure_ros_environment, exit_with, output_file_problem  # noqa: E402

#: Each section: (module of benchmarks/, function); imported when run.
SECTIONS = {
    "model": ("model", "bench_model_section"),
    "mpc": ("mpc", "bench_mpc"),
    "gs": ("gs", "bench_gs"),
    "nav": ("nav", "bench_nav"),
    "stack": ("stack", "bench_stack"),
    "recorder": ("recorder", "bench_recorder"),
    "campaign": ("campaign", "bench_campaign"),
    "demo": ("demo", "bench_demo"),
}


#: The goals some figures are held to (issue 24's speed goals, the MPC step's budget): key -> (op, bound).
GOALS = {"model_speedup_vs_python": (">=", 20.0), "campaign_speedup_vs_reference": (">=", 5.0),
         "campaign_10000_runs_h": ("<=", 0.17), "stack_efficiency": (">=", 0.7), "stack_efficiency_gs": (">=", 0.7),
         "demo_report_share": ("<=", 0.1), "demo_wall_over_stacks": ("<=", 1.2),
         "recorder_cpu_ms_per_mission_s": ("<=", 5.0), "mpc_step_us_p99": ("<=", 200.0)}


def results_page(results: dict, sections: list[str]) -> str:
    """The figures as the docs' results page's body: every key, its goal and whether it is met."""
    from _results import markdown_table

    rows = []
    for key, value in results.items():
        goal = GOALS.get(key)
        if goal is None:
            rows.append([f"`{key}`", "", value, ""])
            continue
        op, bound = goal
        met = value >= bound if op == ">=" else value <= bound
        rows.append([f"`{key}`", f"{op} {bound:g}", value, "met" if met else "**missed**"])
    return (f"Sections: {', '.join(sections)}, each in a process of its own (`bench.py`'s docstring says what "
            "every key measures). Absolute times drift on a shared machine: compare ratios taken in one run, "
            "and read `mpc_cvxpy_step_us_p50` (somebody else's code) as the day's yardstick beside the "
            "loop's.\n\n" + markdown_table(["key", "goal", "measured", ""], rows))


def run_section(name: str) -> dict:
    """The figures of section ``name`` (its module imported now)."""
    import importlib

    module, function = SECTIONS[name]
    return getattr(importlib.import_module(f"benchmarks.{module}"), function)()


def _section_in_own_process(name: str) -> dict:
    """``bench.py <name>`` in a new process (its figures printed as it goes); the figures it wrote.

    (In one process, the stack measured after the MPC and GS sections ran at 0.47 of the ceiling
    where it gives 0.64 alone: a figure must not depend on what ran before it.)
    """
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / f"{name}.json"
        with subprocess.Popen([sys.executable, str(Path(__file__).resolve()), name, "--json", str(out)],
                              stdout=subprocess.PIPE, text=True) as child:
            for line in child.stdout:
                if not line.startswith(f"wrote {out}"):  # its file is this function's, not the user's
                    print(line, end="", flush=True)
        if child.returncode != 0 or not out.is_file():
            raise RuntimeError(f"bench.py {name} exited {child.returncode}")
        return json.loads(out.read_text(encoding="utf-8"))


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("section", choices=[*SECTIONS, "all"])
    parser.add_argument("--json", metavar="FILE")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/speed.md")
    args = parser.parse_args(argv)
    problem = output_file_problem(args.json, "--json")
    if problem:  # before any work, not after it
        print(f"bench.py: {problem}", file=sys.stderr)
        return 2
    configure_ros_environment(None)
    results: dict = {}
    if args.section == "all":  # each section in a process of its own: none inherits another's threads or heap
        for name in SECTIONS:
            try:
                results.update(_section_in_own_process(name))
            except RuntimeError as exc:
                print(f"bench.py: {exc}", file=sys.stderr)
                return 1
    else:
        figures = run_section(args.section)
        for key, value in figures.items():
            print(f"{key:32s} {value}", flush=True)
        results.update(figures)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    if args.docs:
        from _results import write_results

        sections = list(SECTIONS) if args.section == "all" else [args.section]
        page = write_results("speed.md" if args.section == "all" else f"speed_{args.section}.md",
                             f"Speed ({', '.join(sections)})", f"scripts/bench.py {args.section} --docs",
                             results_page(results, sections))
        print(f"wrote {page}")
    return 0


if __name__ == "__main__":
    exit_with(main)
