#!/usr/bin/env python3
"""Run a mission: simulator, guidance, controller(s) and recorder, then a comparison report.

  run_mission.py --scenario circle_depth --controller both
  run_mission.py --scenario my_scenario.yaml --controller mpc --processes
  run_mission.py --scenario seed_mpc_pulse --controller mpc --mpc-preset seed --rtf 5
  run_mission.py --fleet lawnmower_three          (a fleet: every vehicle's stack in its namespace)

One run per controller (each its own bag), in lockstep by default (deterministic, as fast
as the machine allows) or paced at --rtf. All nodes share one process unless --processes,
which starts each node as its own process talking over DDS on loopback. Everything goes to
a new directory <out>/<scenario>_<time>/ (nothing is ever overwritten): one bag per
controller, report.html (figures embedded), figures/*.png, metrics.json and timing.json (wall
times of each stack and of the report). --compare-laws adds the three guidance laws flown on the
pure core (guidance_laws.json; six whole-scenario runs, about 15 s for circle_depth). Ctrl-C ends the
run cleanly with the bags finished. Discovery is localhost-only; --domain-id picks the domain.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import signal
import sys


def _interrupted_early(signum, frame):
    """Until main() has its own handlers: a Ctrl-C during the first imports, one line and exit 130."""
    print("run_mission.py: interrupted before the first run; nothing was recorded", file=sys.stderr)
    sys.exit(130)


signal.signal(signal.SIGINT, _interrupted_early)

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import os  # noqa: E402
import time  # noqa: E402
from datetime import datetime  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import REPO, ArgumentParser, configure_ros_environment, exit_with, number, safe_child  # noqa: E402
from infante_core.errors import InfanteError  # noqa: E402


def _progress(total: float, label: str):
    from tqdm import tqdm

    bar = tqdm(total=round(total), unit="s sim", desc=label, leave=True, dynamic_ncols=True,
               disable=not sys.stderr.isatty() and os.environ.get("INFANTE_PROGRESS") != "1")
    state = {"last": 0}

    def update(sim_time: float) -> None:
        now = int(sim_time)
        if now > state["last"]:
            bar.update(now - state["last"])
            state["last"] = now

    return bar, update


def run_processes(scenario, controller: str, bag: Path, domain_id: int | None, rtf: float | None,
                  stop: dict, compression: str = "zstd", live: dict | None = None) -> dict:
    """Each node its own process (scripts/start_node.py), run by :func:`infante_missions.stack.run_processes`."""
    from infante_missions.stack import run_processes as run_stack_processes

    result = run_stack_processes(scenario, controller, bag, REPO / "scripts" / "start_node.py", domain_id=domain_id,
                                 rtf=rtf, should_stop=lambda: stop["flag"], compression=compression, live=live)
    if not result.completed:
        print(f"run_mission.py: {scenario.name}/{controller} cut short: {result.stop_reason}", file=sys.stderr)
    rtf_measured = result.real_time_factor if result.completed else float("nan")  # else: the bag tells
    return {"bag": bag, "real_time_factor": rtf_measured, "wall_time_s": result.wall_time_s, "sim_time_s": None,
            "completed": result.completed, "stop_reason": result.stop_reason, "health": result.health}


def listen_problem(host: str, port: int) -> str:
    """Why the live view could not listen on ``host``:``port`` ("" when it can), checked before any work."""
    import socket

    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as exc:
        return f"not an address of this machine ({exc})"
    family, kind, proto, _, address = infos[0]
    with socket.socket(family, kind, proto) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind(address)
        except OSError as exc:
            return f"cannot listen there ({exc.strerror or exc})"
    return ""


def _start_domain_probe():
    """:func:`infante_ros.discovery.pick_domain` in a thread; its future.

    Picking a free domain listens for other nodes for a second; that wait overlaps the imports
    and the scenario's loading instead of adding to them. The thread is an ordinary one: a run
    that fails before it needs the domain still exits cleanly once the probe is done.
    """
    from concurrent.futures import ThreadPoolExecutor

    from infante_ros.discovery import pick_domain

    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="infante-domain-probe")
    future = pool.submit(pick_domain)
    pool.shutdown(wait=False)
    return future


def fail(message: str, code: int = 2) -> int:
    """One line on stderr, a non-zero exit."""
    print(f"run_mission.py: {message}", file=sys.stderr)
    return code


def write_timing(run_dir: Path, runs: dict, report_s: float, runs_and_report_s: float) -> None:
    """timing.json: wall time [s] of each stack, of the report, and of everything after set-up."""
    import json

    stacks = {name: round(run.get("stack_wall_s", 0.0), 3) for name, run in runs.items()}
    total_stacks = sum(stacks.values())
    figures = {"stack_wall_s": stacks, "report_wall_s": round(report_s, 3),
               "runs_and_report_wall_s": round(runs_and_report_s, 3),
               "report_share": round(report_s / total_stacks, 4) if total_stacks > 0 else None}
    (run_dir / "timing.json").write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")


def make_run_dir(base: Path, scenario_name: str) -> Path:
    """A new directory ``base/<scenario>_<time>`` (suffixed when it exists); never an existing one."""
    if base.exists() and not base.is_dir():
        raise ValueError("is not a directory")
    base.mkdir(parents=True, exist_ok=True)
    run_dir = safe_child(base, f"{scenario_name}_{datetime.now().strftime('%Y%m%d-%H%M%S')}")
    suffix = 1
    while run_dir.exists():
        run_dir = safe_child(base, f"{run_dir.name.split('__')[0]}__{suffix}")
        suffix += 1
    run_dir.mkdir(parents=True)
    return run_dir


def _readable_bag(bag: Path) -> bool:
    return (Path(bag) / "metadata.yaml").is_file()


def take_domain(args, domain_probe, run_dir: Path) -> str:
    """Claim the run's DDS domain (``--domain-id``, ``ROS_DOMAIN_ID``, else a free one): '' or why not.

    When it cannot, ``run_dir`` (still empty) is removed.
    """
    from infante_ros.discovery import stack_on

    chosen = args.domain_id is not None or os.environ.get("ROS_DOMAIN_ID", "").strip() != ""
    try:
        args.domain_id = domain_probe.result()  # ROS_DOMAIN_ID when given (--domain-id sets it), else a free one
    except (RuntimeError, ValueError) as exc:
        run_dir.rmdir()
        return str(exc)
    os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    from infante_ros.discovery import adopt_claim, claim_domain, claim_fd, lock_path

    adopted = args.domain_lock_fd is not None and adopt_claim(args.domain_lock_fd, args.domain_id)
    if chosen and not adopted:  # (a caller that holds the domain has looked at it: a test, another script)
        if claim_fd(args.domain_id) is None and not claim_domain(args.domain_id):  # another run holds it
            run_dir.rmdir()
            return (f"DDS domain {args.domain_id} is taken by another INFANTE run (it holds "
                    f"{lock_path(args.domain_id)}); choose another --domain-id, or leave it out for a free one")
        taken = stack_on(args.domain_id)
        if taken:  # the other run goes on undisturbed: nothing of this one ever joined its domain
            run_dir.rmdir()
            return (f"DDS domain {args.domain_id} is taken by another INFANTE run (nodes {taken}); "
                    "choose another --domain-id, or leave it out for a free one")
    return ""


def prepare_run(args, name: str, domain_probe, stop: dict) -> Path | int:
    """The run's new directory with its DDS domain taken; or the exit code (said in one line) when it cannot."""
    try:
        run_dir = make_run_dir(Path(args.out), name)
    except (OSError, ValueError) as exc:
        return fail(f"--out {args.out}: {exc}")
    problem = take_domain(args, domain_probe, run_dir)
    if problem:
        return fail(problem)
    if stop["flag"]:  # Ctrl-C or SIGTERM while it got ready: nothing ran
        run_dir.rmdir()
        return fail("interrupted before the first run; nothing was recorded", 130)
    return run_dir


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", help="a scenario name (see --list) or a YAML file")
    parser.add_argument("--fleet", help="a fleet scenario instead (config/fleets: e.g. lawnmower_three, or a YAML "
                                        "file): every vehicle's stack in its namespace, one bag, the fleet's report")
    parser.add_argument("--controller", choices=["mpc", "gs", "both", "open_loop"], default="both")
    parser.add_argument("--processes", action="store_true", help="one process per node, DDS on loopback")
    parser.add_argument("--rtf", type=number(0.01, 1000.0), default=None,
                        help="paced at this real-time factor (default lockstep)")
    parser.add_argument("--out", default="out", help="base output directory (default ./out)")
    parser.add_argument("--duration", type=number(0.1, 1e6, unit="s"), default=None,
                        help="override the scenario's duration [s]")
    parser.add_argument("--mpc-preset", default=None, help="override the scenario's MPC preset (tuned, seed)")
    parser.add_argument("--domain-id", type=number(0, 232, integer=True), default=None, help="ROS_DOMAIN_ID (0..232)")
    parser.add_argument("--executor", choices=["events", "single"], default="events")
    parser.add_argument("--compression", default="zstd", metavar="{zstd,zstd:LEVEL,lz4,none}",
                        help="bag chunk compression (default zstd at level 3: about a fifth of the disk; "
                             "zstd:19 is 9 %% smaller for 70 times the CPU)")
    parser.add_argument("--live", type=int, nargs="?", const=8765, default=None, metavar="PORT",
                        help="serve the running stack to Foxglove over WebSocket (default port 8765)")
    parser.add_argument("--live-host", default="127.0.0.1",
                        help="address the live view listens on (default 127.0.0.1: this machine only)")
    parser.add_argument("--compare-laws", action="store_true",
                        help="also fly LOS, ILOS and ALOS on the pure core and compare them (guidance_laws.json)")
    parser.add_argument("--list", action="store_true", help="list the scenarios and exit")
    parser.add_argument("--domain-lock-fd", type=int, default=None, help=argparse.SUPPRESS)  # a caller's claim
    args = parser.parse_args(argv)
    stop = {"flag": False}

    def on_signal(signum, frame):
        stop["flag"] = True  # the run loop ends, the bags are finished, the report covers what ran

    # from the start: a signal while it imports and probes for a domain ends it cleanly too
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    configure_ros_environment(args.domain_id)
    if args.rtf is not None and not (0.01 <= args.rtf <= 1000):
        parser.error(f"--rtf must be within [0.01, 1000], got {args.rtf}")
    if args.live is not None and not 0 <= args.live <= 65535:
        parser.error(f"--live PORT must be within 0..65535, got {args.live}")
    if not args.out.strip():
        return fail("--out '': give a directory for the run (default ./out)")
    from infante_missions.scenario import compression_problem

    if compression_problem(args.compression):
        return fail(f"--compression: {compression_problem(args.compression)}")
    live = {"port": args.live, "host": args.live_host} if args.live is not None else None
    if live is not None:
        problem = listen_problem(args.live_host, args.live)
        if problem:
            return fail(f"--live-host {args.live_host!r} --live {args.live}: {problem}")
    if live is not None:
        print(f"live view: ws://{args.live_host}:{args.live} (Foxglove: Open connection -> Foxglove WebSocket; "
              f"layout foxglove/{'fleet' if args.fleet else 'infante'}.json)"
              f"{'' if args.rtf else '; add --rtf 1 to watch at real time'}",
              flush=True)

    domain_probe = None if args.list else _start_domain_probe()  # the flags are checked: now it may listen
    from infante_missions.report import write_report
    from infante_missions.scenario import ScenarioError, check_mpc_preset, list_scenarios, load_scenario
    from infante_sim.params import load_parameters

    if args.list:
        for name in list_scenarios():
            print(name)
        return 0
    if args.fleet:
        if args.scenario:
            parser.error("--fleet and --scenario are two kinds of run: give one")
        return run_fleet_mission(args, stop, live, domain_probe)
    if not args.scenario:
        parser.error("--scenario is required (a name from --list, or a YAML file)")
    try:
        scenario = load_scenario(args.scenario)
        if args.mpc_preset is not None:
            check_mpc_preset(args.mpc_preset, "--mpc-preset")
    except ScenarioError as exc:
        return fail(str(exc))
    if args.duration is not None:
        if not 0.1 <= args.duration <= 1e6:
            parser.error(f"--duration must be within [0.1, 1e6] s, got {args.duration}")
        scenario = dataclasses.replace(scenario, duration_s=args.duration)
    if args.mpc_preset is not None:
        scenario = dataclasses.replace(scenario, mpc={**scenario.mpc, "preset": args.mpc_preset})
    controllers = [c for c in ("mpc", "gs") if c in scenario.controllers] if args.controller == "both" \
        else [args.controller]
    missing = [c for c in controllers if c not in scenario.controllers]
    if missing or not controllers:
        parser.error(f"scenario '{scenario.name}' runs {list(scenario.controllers)}, not {missing or args.controller}")

    run_dir = prepare_run(args, scenario.name, domain_probe, stop)
    if isinstance(run_dir, int):
        return run_dir
    runs: dict[str, dict] = {}
    started = time.perf_counter()
    for controller in controllers:
        bag = safe_child(run_dir, f"bag_{controller}")
        print(f"running {scenario.name} with {controller}: {scenario.duration_s:g} s of sim time "
              f"(DDS domain {args.domain_id})", flush=True)
        stack_start = time.perf_counter()
        try:
            if args.processes:
                runs[controller] = run_processes(scenario, controller, bag, args.domain_id, args.rtf, stop,
                                                 args.compression, live)
            else:
                runs[controller] = run_in_process_with_bar(scenario, controller, bag, args, stop, live)
        except (RuntimeError, OSError, InfanteError) as exc:  # a node died, the disk is full, a bad input ...
            print(f"run_mission.py: {scenario.name}/{controller}: {exc}", file=sys.stderr)
            runs[controller] = {"bag": bag, "completed": False, "stop_reason": str(exc).splitlines()[0]}
        runs[controller]["stack_wall_s"] = time.perf_counter() - stack_start
        if stop["flag"]:
            print("\ninterrupted: bags finished, writing the report of what ran", flush=True)
            break
    runs = {name: run for name, run in runs.items() if _readable_bag(run["bag"])}
    if not runs:
        print("run_mission.py: nothing was recorded", file=sys.stderr)
        return 130 if stop["flag"] else 3
    report_start = time.perf_counter()
    try:
        # an interrupted run's report covers what ran; the law comparison (three whole-scenario runs on
        # the pure core per controller) is for a finished mission
        result = write_report(scenario, runs, run_dir, load_parameters().fin_limit,
                              compare_guidance_laws=args.compare_laws and not stop["flag"])
    except OSError as exc:
        return fail(f"writing the report in {run_dir}: {exc}")
    write_timing(run_dir, runs, report_s=time.perf_counter() - report_start,
                 runs_and_report_s=time.perf_counter() - started)
    print()
    print(result["table"])
    print()
    print(f"report:  {result['report']}")
    print(f"figures: {result['report'].parent / 'figures'}")
    for name, run in runs.items():
        print(f"bag ({name}): {run['bag']}")
    print(f"metrics: {run_dir / 'metrics.json'}")
    return verdict(runs, interrupted=stop["flag"])


def run_fleet_mission(args, stop: dict, live: dict | None, domain_probe) -> int:
    """``--fleet``: the fleet through ROS (infante_missions.fleet_stack), its bag, its report, an honest exit code."""
    from infante_missions.fleet import FleetConfigError, load_fleet
    from infante_missions.fleet_report import write_fleet_report
    from infante_missions.fleet_stack import run_fleet_stacks
    from infante_missions.verdict import EXIT_FAILED

    try:
        fleet = load_fleet(args.fleet)
    except (FleetConfigError, OSError, ValueError) as exc:
        return fail(f"--fleet {args.fleet}: {exc}")
    if args.duration is not None:
        fleet = dataclasses.replace(fleet, duration_s=args.duration)
    if args.processes or args.mpc_preset is not None or args.compare_laws:
        return fail("--fleet runs every vehicle in this process with its fleet's controller: --processes, "
                    "--mpc-preset and --compare-laws are for --scenario")
    run_dir = prepare_run(args, fleet.name, domain_probe, stop)
    if isinstance(run_dir, int):
        return run_dir
    bag = safe_child(run_dir, "bag")
    print(f"flying {fleet.name}: {len(fleet.vehicles)} vehicles (/infante_1 .. /infante_{len(fleet.vehicles)}), "
          f"{fleet.duration_s:g} s of sim time (DDS domain {args.domain_id})", flush=True)
    bar, update = _progress(fleet.duration_s, fleet.name)
    try:
        result = run_fleet_stacks(fleet, bag, domain_id=args.domain_id, rtf=args.rtf,
                                  should_stop=lambda: stop["flag"], progress=update, live=live)
    except (RuntimeError, OSError, InfanteError) as exc:
        bar.close()
        print(f"run_mission.py: {fleet.name}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    bar.close()
    if not _readable_bag(bag):
        print("run_mission.py: nothing was recorded", file=sys.stderr)
        return 130 if stop["flag"] else 3
    try:
        report = write_fleet_report(fleet, result, bag, run_dir)
    except OSError as exc:
        return fail(f"writing the report in {run_dir}: {exc}")
    print()
    print(report["table"])
    print()
    print(f"report:  {report['report']}")
    print(f"bag:     {bag}")
    print(f"metrics: {run_dir / 'metrics.json'}")
    for namespace, why in result.lost.items():
        print(f"run_mission.py: {namespace} lost: {why}", file=sys.stderr)
    if result.stop_reason and not result.lost:
        print(f"run_mission.py: {fleet.name}: {result.stop_reason}", file=sys.stderr)
    for namespace, health in result.health.items():
        if health.degraded_reasons:
            print(f"run_mission.py: {namespace} degraded: {'; '.join(health.degraded_reasons)}", file=sys.stderr)
    return result.exit_code(stop["flag"])


def verdict(runs: dict, interrupted: bool) -> int:
    """The run's health per controller (one line each), then the exit code (infante_missions.verdict's table)."""
    from infante_missions.verdict import EXIT_DEGRADED, EXIT_FAILED, exit_code

    codes = []
    for name, run in runs.items():
        health = run.get("health")
        if health is not None:
            h = health
            print(f"health ({name}): commands applied {h.commands_applied}, missed {h.commands_missed}, dropped "
                  f"{h.commands_dropped}, rejected {h.commands_rejected}; safe command {h.safe_command_episodes} "
                  f"episodes, {h.safe_command_s:g} s; controller safe commands {h.controller_safe_commands}; samples "
                  f"refused as ahead {h.samples_refused_ahead}; steps on a stale sample {h.late_steps}")
        codes.append(exit_code(run.get("completed", True), health, interrupted))
    severity = {130: 3, EXIT_FAILED: 2, EXIT_DEGRADED: 1}  # interrupted, then failed, then degraded, then 0
    code = max(codes, key=lambda c: severity.get(c, 0), default=0)
    if code == EXIT_FAILED:
        cut = [name for name, run in runs.items() if not run.get("completed", True)]
        print(f"run_mission.py: runs cut short: {', '.join(cut)} (see the report)", file=sys.stderr)
    elif code == EXIT_DEGRADED:
        for name, run in runs.items():
            reasons = run["health"].degraded_reasons if run.get("health") is not None else []
            if reasons:
                print(f"run_mission.py: {name} degraded: {'; '.join(reasons)} (exit {EXIT_DEGRADED})", file=sys.stderr)
    return code


def run_in_process_with_bar(scenario, controller: str, bag: Path, args, stop: dict, live: dict | None = None) -> dict:
    from infante_missions.stack import run_in_process

    bar, update = _progress(scenario.duration_s, f"{scenario.name}/{controller}")
    paced = {"mode": "paced", "real_time_factor": args.rtf} if args.rtf is not None else None
    try:
        result = run_in_process(scenario, controller, bag, executor=args.executor, domain_id=args.domain_id,
                                progress=update, should_stop=lambda: stop["flag"], sim_overrides=paced,
                                compression=args.compression, live=live,  # ends with its sim time, or a stall
                                keep_series=True)  # the report reads the recorded series from memory
    finally:
        bar.close()
    if not result.completed:
        print(f"run_mission.py: {scenario.name}/{controller} cut short: {result.stop_reason}", file=sys.stderr)
    return {"bag": bag, "real_time_factor": result.real_time_factor, "wall_time_s": result.wall_time_s,
            "completed": result.completed, "stop_reason": result.stop_reason, "raw": result.raw,
            "health": result.health}


if __name__ == "__main__":
    exit_with(main)
