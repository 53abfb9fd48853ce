#!/usr/bin/env python3
"""Monte Carlo campaigns of the MPC and the gain-scheduled controller, on dask.distributed.

A campaign file (YAML; see infante_missions.campaign) names the scenarios, the controllers,
the dispersions, the success criteria, the runs and the master seed; `default` is the 8 m
depth change with the plant dispersed (200 runs per controller).

  robustness.py                                   # the default campaign, embedded cluster of 2 workers
  robustness.py wide --runs 50 --json mc.json     # a shipped campaign (or a YAML path), fewer runs
  robustness.py --scheduler tcp://HOST:8786       # on a cluster: `dask scheduler` + `dask worker tcp://HOST:8786`

Results stream to OUT/runs.parquet/ (one row per run) as runs finish; a rerun of the same
campaign skips the runs already there (raise --runs to extend it). OUT/report.html shows the
success rates with Wilson 95 % intervals, the worst runs, what drives the failures, the
histograms. --spot-checks K flies the first K samples per controller through the ROS stack,
each on a DDS domain of its own, and compares them with the pure-core runs.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import dataclasses
import json
import math
import signal
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import (  # noqa: E402
    ArgumentParser,
    configure_ros_environment,
    exit_with,
    number,
    output_dir_problem,
    output_file_problem,
)


def fail(message: str, code: int = 2) -> int:
    """One line on stderr, a non-zero exit."""
    print(f"robustness.py: {message}", file=sys.stderr)
    return code


def spot_check(campaign, scenario_name: str, controller: str, index: int, out: Path, domain_id: int) -> dict:
    """Run ``index`` of the campaign through the ROS stack (one process, its own domain); the bag's metrics."""
    from infante_missions.campaign import _nominal, dispersed_scenario, draw_run, perturbed_plant
    from infante_missions.report import bag_metrics
    from infante_missions.stack import run_in_process
    from infante_sim.params import write_parameters

    draw = draw_run(campaign, index)
    scenario = dispersed_scenario(campaign.scenario(scenario_name), campaign, draw)
    plant_file = write_parameters(perturbed_plant(_nominal(), draw), out / f"plant_{index}.yaml",
                                  note=f"campaign {campaign.name} run {index}")
    bag = out / f"spot_{scenario_name}_{controller}_{index}"
    run_in_process(scenario, controller, bag, domain_id=domain_id, sim_overrides={"params_file": str(plant_file)})
    metrics, _ = bag_metrics(bag, _nominal().fin_limit)
    return metrics


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("campaign", nargs="?", default="default", help="a campaign name or YAML file (default)")
    parser.add_argument("--runs", type=number(1, 10_000_000, integer=True),
                        help="runs per scenario and controller (overrides the file's)")
    parser.add_argument("--seed", type=number(0, 2**31 - 1, integer=True), help="master seed (overrides the file's)")
    parser.add_argument("--workers", type=number(1, 64, integer=True), default=2,
                        help="embedded cluster's worker processes (default 2)")
    parser.add_argument("--scheduler", help="run on this dask scheduler instead (tcp://HOST:PORT)")
    parser.add_argument("--guidance-law", help="fly every scenario of the campaign with this path-following law "
                        "('los', 'ilos', 'alos', 'lyapunov'; default each scenario's own); results go to "
                        "out/campaigns/<name>-<law> unless --out says otherwise")
    parser.add_argument("--out", help="results directory (default out/campaigns/<name>)")
    parser.add_argument("--json", help="write the summary (mc_success_<c>, mc_success_ci95_<c>, mc_runs, ...)")
    parser.add_argument("--no-report", action="store_true", help="skip the HTML report")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--dashboard", action="store_true",
                        help="serve dask's dashboard on 127.0.0.1 (default: the embedded cluster has no HTTP server)")
    parser.add_argument("--spot-checks", type=number(0, 1000, integer=True), default=0,
                        help="samples per controller through ROS (default 0)")
    parser.add_argument("--domain-id", type=int, default=None, help="DDS domain of the spot checks (default: free)")
    args = parser.parse_args(argv)
    problem = output_file_problem(args.json, "--json") or output_dir_problem(args.out, "--out")
    if problem:  # before any work, not after it
        return fail(problem)
    if args.workers < 1:
        return fail(f"--workers must be >= 1, got {args.workers}")
    if args.spot_checks < 0:
        return fail(f"--spot-checks must be >= 0, got {args.spot_checks}")
    configure_ros_environment(args.domain_id)
    import warnings

    warnings.filterwarnings("ignore")
    from infante_missions.campaign import CampaignError, load_campaign
    from infante_missions.campaign_engine import CampaignRunError, close, open_client, run_campaign, summarize, warm_up

    if args.runs is not None and not 1 <= args.runs <= 10_000_000:
        return fail(f"--runs must be within 1..10000000, got {args.runs}")
    if args.seed is not None and not 0 <= args.seed < 2**63:
        return fail(f"--seed must be within 0..2^63-1, got {args.seed}")
    try:
        campaign = load_campaign(args.campaign)
    except CampaignError as exc:
        return fail(str(exc))
    campaign = dataclasses.replace(campaign, runs=args.runs if args.runs is not None else campaign.runs,
                                   seed=args.seed if args.seed is not None else campaign.seed)
    if args.guidance_law is not None:
        from infante_control.guidance.laws import GUIDANCE_LAWS

        if args.guidance_law not in GUIDANCE_LAWS:
            return fail(f"--guidance-law: {args.guidance_law!r} is not one of {GUIDANCE_LAWS}")
        campaign = dataclasses.replace(campaign, name=f"{campaign.name}-{args.guidance_law}", scenarios=tuple(
            dataclasses.replace(s, guidance=dict(s.guidance, guidance_law=args.guidance_law))
            for s in campaign.scenarios))
    out = Path(args.out or f"out/campaigns/{campaign.name}")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return fail(f"--out {out}: cannot create it ({exc.strerror})")
    stop = {"flag": False}

    def request_stop(signum, frame):
        stop["flag"] = True

    previous = signal.signal(signal.SIGINT, request_stop)
    try:
        client, owned = open_client(args.scheduler, args.workers, dashboard=args.dashboard)
        if args.dashboard and client.dashboard_link:
            print(f"dask dashboard: {client.dashboard_link}", flush=True)
    except CampaignRunError as exc:
        return fail(str(exc))
    try:
        warm_up(client)
        outcome = run_campaign(campaign, out, client, progress=not args.no_progress, stop=lambda: stop["flag"])
    except CampaignRunError as exc:
        return fail(str(exc))
    finally:
        close(client, owned)
        signal.signal(signal.SIGINT, previous)
    total = len(campaign.run_keys())
    rate = outcome.ran / outcome.elapsed_s if outcome.elapsed_s > 0 else math.nan
    print(f"campaign '{campaign.name}': {outcome.ran} runs now ({rate:.2f} runs/s on {outcome.workers} workers), "
          f"{outcome.skipped} already done, {outcome.table.num_rows}/{total} on disk in {out / 'runs.parquet'}")
    summary = summarize(outcome.table, campaign)
    summary["timing"] = {"runs_now": outcome.ran, "elapsed_s": round(outcome.elapsed_s, 1),
                         "runs_per_s": round(rate, 3), "workers": outcome.workers}
    for c in campaign.controllers:
        if f"mc_success_{c}" in summary:
            low, high = summary[f"mc_success_ci95_{c}"]
            print(f"  {c:4s}: {100 * summary[f'mc_success_{c}']:6.2f} % meet the criteria over "
                  f"{summary[f'mc_completed_{c}']} runs (Wilson 95 % {100 * low:.2f}-{100 * high:.2f} %)")
            for r in summary["worst"][c][:3]:
                print(f"        worst {r['scenario']} #{r['index']}: margin {r['margin']:.3f} {r['failed']}")
    if not args.no_report and outcome.table.num_rows:
        from infante_missions.campaign_report import write_report

        try:
            print(f"report: {write_report(outcome.table, campaign, out, summary)}")
        except (OSError, ValueError) as exc:  # the runs are on disk; the report can be redone by a rerun
            print(f"robustness.py: the report could not be written ({exc}); the runs are in {out / 'runs.parquet'}",
                  file=sys.stderr)
    if args.spot_checks and not stop["flag"]:
        summary["spot_checks"] = _spot_checks(campaign, outcome.table, args.spot_checks, out, args.domain_id)
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2, default=str) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    if outcome.errors:
        return fail(f"{len(outcome.errors)} run(s) raised (not stored; a rerun retries them); first: "
                    f"{outcome.errors[0]}", 1)
    if stop["flag"]:
        return fail(f"stopped on request; {outcome.table.num_rows}/{total} runs kept; rerun to continue", 130)
    return 0


def _spot_checks(campaign, table, count: int, out: Path, domain_id: int | None) -> list[dict]:
    from infante_ros.discovery import pick_domain

    rows = {(r["scenario"], r["controller"], r["index"]): r for r in table.to_pylist()}
    spots = []
    for scenario in campaign.scenarios:
        for c in campaign.controllers:
            for index in range(min(count, campaign.runs)):
                core = rows.get((scenario.name, c, index))
                if core is None:
                    continue
                domain = domain_id if domain_id is not None else pick_domain()  # each its own free domain
                ros = spot_check(campaign, scenario.name, c, index, out, domain)
                entry = {"scenario": scenario.name, "controller": c, "index": index, "domain_id": domain}
                for metric in campaign.criteria:
                    entry[f"{metric}_core"], entry[f"{metric}_ros"] = core[metric], ros.get(metric)
                spots.append(entry)
                print(f"  spot check {scenario.name}/{c} #{index} through ROS (domain {domain}): "
                      + ", ".join(f"{m} {entry[f'{m}_ros']:.4g} (core {entry[f'{m}_core']:.4g})"
                                  for m in campaign.criteria))
    return spots


if __name__ == "__main__":
    exit_with(main)
