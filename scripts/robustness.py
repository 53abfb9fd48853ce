#!/usr/bin/env python3
"""Monte Carlo robustness of the MPC and the gain-scheduled controller (see
infante_missions.monte_carlo for what is perturbed and what "meets the depth goals" means).

  robustness.py                         # 200 runs per controller on the pure core, 2 workers
  robustness.py --runs 50 --spot-checks 2 --json mc.json --out out/robustness

It prints the fraction meeting the goals per controller, the worst cases with their
parameters, writes a plot, and spot-checks a few samples through the ROS stack (the
simulator node loads the perturbed plant from a parameter file; the controllers keep the
nominal model) and compares their figures with the pure-core runs.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import configure_ros_environment  # noqa: E402


def _work(args):
    from infante_missions.monte_carlo import run_sample
    from infante_sim.params import load_parameters

    sample, controller = args
    return run_sample(load_parameters(), sample, controller)


def spot_check(sample, controller: str, out: Path, domain_id: int | None) -> dict:
    import dataclasses

    from infante_missions.monte_carlo import NOISE, perturbed
    from infante_missions.report import bag_metrics
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process
    from infante_sim.params import load_parameters, write_parameters

    params = load_parameters()
    plant_file = write_parameters(perturbed(params, sample), out / f"plant_{sample.index}.yaml",
                                  note=f"monte carlo sample {sample.index}")
    scenario = dataclasses.replace(
        load_scenario("seed_mpc_pulse"), name=f"mc_{sample.index}", duration_s=60.0,
        guidance={**load_scenario("seed_mpc_pulse").guidance, "depth_profile": "step", "depth_final_m": 18.0,
                  "depth_start_s": 5.0})
    bag = out / f"spot_{controller}_{sample.index}"
    run_in_process(scenario, controller, bag, domain_id=domain_id, sim_overrides={
        "params_file": str(plant_file), "current_north_mps": sample.current_ned[0],
        "current_east_mps": sample.current_ned[1], "noise_depth_std_m": NOISE.depth_m,
        "noise_attitude_std_rad": NOISE.attitude_rad, "noise_rate_std_rad_s": NOISE.rate_rad_s,
        "noise_velocity_std_mps": NOISE.velocity_mps, "seed": sample.seed})
    metrics, _ = bag_metrics(bag, params.fin_limit)
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=200, help="runs per controller (default 200)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--spot-checks", type=int, default=2, help="samples per controller through ROS")
    parser.add_argument("--out", default="out/robustness")
    parser.add_argument("--json", help="write mc_success_mpc, mc_success_gs, mc_runs and details")
    parser.add_argument("--domain-id", type=int, default=None)
    args = parser.parse_args(argv)
    if args.runs < 1 or args.workers < 1:
        parser.error("--runs and --workers must be >= 1")
    configure_ros_environment(args.domain_id)
    import warnings

    warnings.filterwarnings("ignore")
    from infante_missions.monte_carlo import GOALS, draw_samples, wilson_interval

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    samples = draw_samples(args.runs, args.seed)
    start = time.perf_counter()
    jobs = [(s, c) for c in ("mpc", "gs") for s in samples]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(_work, jobs, chunksize=4))
    elapsed = time.perf_counter() - start
    by = {c: [r for r in results if r["controller"] == c] for c in ("mpc", "gs")}
    summary = {"mc_runs": args.runs, "mc_seconds": round(elapsed, 1), "goals": GOALS}
    print(f"{args.runs} runs per controller in {elapsed:.1f} s ({args.workers} workers); goals: {GOALS}")
    for c, rows in by.items():
        successes = sum(r["success"] for r in rows)
        ok = successes / len(rows)
        low, high = wilson_interval(successes, len(rows))
        summary[f"mc_success_{c}"] = round(ok, 4)
        summary[f"mc_success_{c}_wilson95"] = [round(low, 4), round(high, 4)]
        worst = sorted(rows, key=lambda r: (r["success"], -(r.get("depth_overshoot_pct") or 0)
                                            - 100 * (r.get("steady_state_error_m") or 0)))[:3]
        print(f"  {c:4s}: {successes}/{len(rows)} = {100 * ok:5.1f} % meet the depth goals "
              f"(95 % Wilson interval {100 * low:.1f}-{100 * high:.1f} %)")
        for r in worst:
            print(f"        worst #{r['index']:3d}: overshoot {r.get('depth_overshoot_pct', math.nan):6.2f} %, "
                  f"sse {r.get('steady_state_error_m', math.nan):.3f} m, "
                  f"pitch {r.get('pitch_max_abs_rad', math.nan):.3f} rad; buoyancy x{r['buoyancy_factor']:.3f}, "
                  f"mass x{r['mass_factor']:.3f}, "
                  f"current {r['current_mps']:.2f} m/s {r.get('diverged', '')}")
        summary[f"mc_worst_{c}"] = [{k: r.get(k) for k in ("index", "depth_overshoot_pct", "steady_state_error_m",
                                                          "pitch_max_abs_rad", "buoyancy_factor", "mass_factor",
                                                          "current_mps")} for r in worst]
    _plot(by, out / "monte_carlo.png")
    print(f"plot: {out / 'monte_carlo.png'}")
    spots = []
    for c in ("mpc", "gs"):
        for sample in samples[: args.spot_checks]:
            ros = spot_check(sample, c, out, args.domain_id)
            core = next(r for r in by[c] if r["index"] == sample.index)
            spots.append({"controller": c, "index": sample.index,
                          "overshoot_pct_core": core.get("depth_overshoot_pct"),
                          "overshoot_pct_ros": ros.get("depth_overshoot_pct"),
                          "sse_m_core": core.get("steady_state_error_m"), "sse_m_ros": ros.get("steady_state_error_m")})
            print(f"  spot check {c} #{sample.index} through ROS: overshoot {ros.get('depth_overshoot_pct'):.2f} % "
                  f"(core {core.get('depth_overshoot_pct'):.2f} %), sse {ros.get('steady_state_error_m'):.3f} m "
                  f"(core {core.get('steady_state_error_m'):.3f} m)")
    summary["spot_checks"] = spots
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2, default=str) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


def _plot(by: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for c, rows in by.items():
        for ax, key in zip(axes, ("depth_overshoot_pct", "steady_state_error_m", "pitch_max_abs_rad")):
            values = np.array([r.get(key, np.nan) for r in rows], dtype=float)
            ax.hist(values[np.isfinite(values)], bins=30, alpha=0.6, label=c)
            ax.set_xlabel(key)
    for ax, limit in zip(axes, (5.0, 0.1, 0.35)):
        ax.axvline(limit, color="k", linestyle="--", linewidth=1)
        ax.legend()
    fig.suptitle("Monte Carlo: hydrodynamics +/-20 %, mass and buoyancy +/-2 %, current <= 0.3 m/s, noise")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
