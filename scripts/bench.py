#!/usr/bin/env python3
"""Benchmarks of the INFANTE stack. Figures are printed; --json FILE writes them too.

  bench.py model   model_steps_per_s (pure core RK4 steps at 0.01 s), sim_node_rtf (simulator
                   node in lockstep against a fixed-command controller, one process)
  bench.py all     every section

Absolute times drift on a shared machine; compare ratios taken in one run.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import configure_ros_environment  # noqa: E402


def bench_model(seconds: float = 2.0) -> dict:
    from infante_sim.model import InfanteModel
    from infante_sim.params import load_parameters

    model = InfanteModel(load_parameters())
    x = model.trimmed_state(2.0, depth=20.0)
    command = [0.05, -0.05, 0.1, 150.0]
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(1000):
            x = model.step(x, command, 0.01)
        steps += 1000
    rate = steps / (time.perf_counter() - start)
    return {"model_steps_per_s": round(rate, 1), "model_rtf_at_10ms": round(rate * 0.01, 1)}


def bench_sim_node(sim_seconds: float = 60.0, executor_name: str = "single") -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from infante_control.open_loop_node import OpenLoopNode
    from infante_sim.sim_node import SimNode

    context = Context()
    rclpy.init(context=context, domain_id=77)
    executor = (EventsExecutor if executor_name == "events" else SingleThreadedExecutor)(context=context)
    ctrl = OpenLoopNode(context=context)
    sim = SimNode(context=context, parameter_overrides=[
        Parameter("duration_s", value=sim_seconds), Parameter("wait_for_subscribers", value=1),
        Parameter("initial_depth_m", value=20.0)])
    executor.add_node(ctrl)
    executor.add_node(sim)
    try:
        while not sim.started:
            executor.spin_once(timeout_sec=0.01)
        start = time.perf_counter()
        while not sim.finished:
            executor.spin_once(timeout_sec=0.1)
        wall_s = time.perf_counter() - start
    finally:
        executor.shutdown()
        sim.destroy_node()
        ctrl.destroy_node()
        rclpy.try_shutdown(context=context)
    suffix = "" if executor_name == "single" else f"_{executor_name}"
    return {f"sim_node_rtf{suffix}": round(sim_seconds / wall_s, 2), f"sim_node_steps{suffix}": sim.sim.steps,
            f"sim_node_missed_commands{suffix}": sim.missed_commands}


SECTIONS = {
    "model": lambda: {**bench_model(), **bench_sim_node(), **bench_sim_node(executor_name="events")},
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("section", choices=[*SECTIONS, "all"])
    parser.add_argument("--json", metavar="FILE")
    args = parser.parse_args(argv)
    configure_ros_environment(None)
    results: dict = {}
    for name in SECTIONS if args.section == "all" else [args.section]:
        figures = SECTIONS[name]()
        for key, value in figures.items():
            print(f"{key:32s} {value}")
        results.update(figures)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
