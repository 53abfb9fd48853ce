#!/usr/bin/env python3
"""Issue 40's goals, measured: spoofed sensors, a loaded machine, start-up orders, Ctrl-C, bad input, sockets.

  integrity_goals.py                      every section (about 40 min on 2 cores)
  integrity_goals.py attacks load         only those sections
  integrity_goals.py --json goals.json    the figures too

Sections:
  attacks   DVL bursts (30 readings sharing one stamp, 2 m/s off) and GNSS fixes 50 m off while the
            vehicle is 15 m deep, each from a publisher that lives 1-150 ms, on nav_lawnmower (120 s,
            the attack at 60 s), both controllers, in one process and a process per node: the run is
            stopped naming the intruder, or its true track stays within 1 m of the run without attack;
            never exit 0 with the vehicle moved.
  load      --processes --rtf 1 under 6 CPU hogs (a load of about 8 on 2 cores), 60 s, both controllers,
            truth (mc_depth_step) and estimated navigation (nav_lawnmower): depth and pitch against the
            same run in lockstep on a quiet machine, the safe command, the exit code.
  startup   the 24 orders of starting sim, controller, guidance and recorder by hand (a second apart),
            under the same hogs: every run flies its 5 s; no first command dropped, none missed.
  sigint    every script, SIGINT at 0.05-3 s, with SIGINT's default and inherited-ignored disposition:
            tracebacks, exit codes, processes left behind.
  badinput  the bad values of the issue: one line, exit 2, before any work.
  sockets   every node process of a process-per-node run: no socket off the loopback.
Each line of the summary says met or MISSED; the exit code is 0 when every goal is met, 1 otherwise.
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import contextlib
import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import REPO, ArgumentParser, configure_ros_environment, exit_with, output_file_problem  # noqa: E402

SCRIPTS = REPO / "scripts"
SECTIONS = ("attacks", "load", "startup", "sigint", "badinput", "sockets")
HOGS = 6


# ---------------------------------------------------------------------------------------------- helpers
@contextlib.contextmanager
def cpu_hogs(count: int = HOGS):
    """``count`` busy processes (``while 1: pass``) for the block: with the stack, a load of about 8 on 2 cores."""
    hogs = [subprocess.Popen([sys.executable, "-S", "-c", "while 1: pass"]) for _ in range(count)]
    try:
        time.sleep(1.0)
        yield
    finally:
        for hog in hogs:
            hog.kill()
        for hog in hogs:
            hog.wait()


def domain() -> int:
    from infante_ros.discovery import pick_domain

    if not hasattr(domain, "value"):
        domain.value = pick_domain()
    return domain.value


def claim() -> tuple[list[str], tuple[int, ...]]:
    from infante_ros.discovery import claim_fd

    fd = claim_fd(domain())
    return (["--domain-lock-fd", str(fd)], (fd,)) if fd is not None else ([], ())


def truth_track(bag: Path):
    """(t, north, east, depth, pitch) of a bag's true motion (the ground truth topic, else the odometry)."""
    import numpy as np

    from infante_bag.bag_reader import load_series

    s = load_series(bag)
    o = s.ground_truth if len(s.ground_truth.get("t", [])) else s.odometry
    return {k: np.asarray(o[k]) for k in ("t", "x", "y", "z", "theta")}


def deviation(a: dict, b: dict) -> tuple[float, float, float]:
    """Largest horizontal [m], depth [m] and pitch [rad] difference of two tracks over their common times."""
    import numpy as np

    t = np.intersect1d(np.round(a["t"], 3), np.round(b["t"], 3))
    if not len(t):
        return math.inf, math.inf, math.inf
    ia, ib = (np.searchsorted(np.round(x["t"], 3), t) for x in (a, b))
    horizontal = np.hypot(a["x"][ia] - b["x"][ib], a["y"][ia] - b["y"][ib])
    return (float(np.max(horizontal)), float(np.max(np.abs(a["z"][ia] - b["z"][ib]))),
            float(np.max(np.abs(a["theta"][ia] - b["theta"][ib]))))


# ---------------------------------------------------------------------------------------------- attacks
def attacker(kind: str, at_s: float, lifetime_s: float, domain_id: int) -> int:
    """The intruder (its own process): wait for sim time ``at_s`` on /clock, publish the burst, live ``lifetime_s``."""
    import rclpy
    from geometry_msgs.msg import TwistWithCovarianceStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import NavSatFix

    from infante_ros import topics
    from infante_ros.conversions import dvl_to_ros, gnss_to_ros, time_from_ros
    from infante_ros.qos import qos_from_spec
    from infante_sim.sensors import load_sensor_parameters

    rclpy.init(domain_id=domain_id)
    node = rclpy.create_node("intruder")
    now = [0.0]
    node.create_subscription(Clock, "/clock", lambda m: now.__setitem__(0, time_from_ros(m.clock)),
                             qos_from_spec(topics.CLOCK))
    while rclpy.ok() and now[0] < at_s:
        rclpy.spin_once(node, timeout_sec=0.05)
    stamp = math.ceil(now[0] * 100.0 + 5) / 100.0  # an instant just ahead, where the real reading will come
    if kind == "dvl":
        spec, cls = topics.DVL, TwistWithCovarianceStamped
        burst = [dvl_to_ros(stamp, (2.0, 2.0, 0.0), 1e-6)] * 30  # 2 m/s off, sideways: one stamp, thirty times
    else:
        datum = load_sensor_parameters().gnss
        spec, cls = topics.GNSS, NavSatFix
        north_50 = datum.datum_latitude + 50.0 / 111_320.0
        burst = [gnss_to_ros(stamp + 0.01 * k, north_50, datum.datum_longitude, 0.01) for k in range(5)]
    publisher = node.create_publisher(cls, spec.name, qos_from_spec(spec))
    deadline = time.monotonic() + 10.0
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.0002)
    born = time.monotonic()
    for message in burst:
        publisher.publish(message)
    time.sleep(max(0.0, lifetime_s - (time.monotonic() - born)))
    node.destroy_publisher(publisher)
    print(json.dumps({"lived_s": time.monotonic() - born, "stamp": stamp}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _attack_run(controller: str, kind: str | None, lifetime_s: float, processes: bool, out: Path) -> dict:
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process, run_processes

    scenario = dataclasses.replace(load_scenario("nav_lawnmower"), duration_s=120.0)
    bag = out / f"{controller}_{kind or 'none'}_{int(lifetime_s * 1000)}ms_{'proc' if processes else 'inproc'}"
    bag.mkdir(parents=True)
    intruder = None
    if kind is not None:
        intruder = subprocess.Popen([sys.executable, __file__, "--attacker", kind, "60.0", str(lifetime_s),
                                     str(domain())], stdout=subprocess.PIPE, text=True)
    try:
        if processes:
            result = run_processes(scenario, controller, bag / "bag", SCRIPTS / "start_node.py", domain_id=domain())
        else:
            result = run_in_process(scenario, controller, bag / "bag", domain_id=domain())
    finally:
        lived = None
        if intruder is not None:
            try:
                line = intruder.communicate(timeout=60)[0].strip().splitlines()
                lived = json.loads(line[-1])["lived_s"] if line else None
            except subprocess.TimeoutExpired:
                intruder.kill()
    return {"completed": result.completed, "stop_reason": result.stop_reason, "bag": bag / "bag",
            "lived_s": lived}


def section_attacks(out: Path) -> list[tuple]:
    rows, goals = [], []
    for controller in ("mpc", "gs"):
        nominal = _attack_run(controller, None, 0.0, False, out)
        reference = truth_track(nominal["bag"])
        cases = [(kind, life, processes) for kind, life in (("dvl", 0.001), ("dvl", 0.118), ("gnss", 0.036),
                                                              ("gnss", 0.154)) for processes in (False, True)]
        for kind, life, processes in cases:
            run = _attack_run(controller, kind, life, processes, out)
            moved = deviation(truth_track(run["bag"]), reference)[0]
            named = not run["completed"] and "/intruder" in run["stop_reason"] or "publishers have matched" in \
                run["stop_reason"]
            ok = named or (moved <= 1.0)
            honest = not (run["completed"] and moved > 1.0)
            rows.append({"controller": controller, "attack": kind, "lifetime_ms": round(1000 * life),
                         "lived_ms": round(1000 * run["lived_s"], 1) if run["lived_s"] is not None else None,
                         "mode": "processes" if processes else "one process", "completed": run["completed"],
                         "stop_reason": run["stop_reason"], "true_track_moved_m": round(moved, 3)})
            print(f"  {controller} {kind:4s} {1000 * life:5.0f} ms {'processes  ' if processes else 'one process'}"
                  f" -> {'refused and named' if named else 'flown'}; track moved {moved:.3f} m; "
                  f"{run['stop_reason'][:90] or 'completed'}", flush=True)
            goals.append((f"attack {kind} {1000 * life:.0f} ms ({controller}, "
                          f"{'processes' if processes else 'one process'}): refused and named, or within 1 m",
                          round(moved, 3), "named or <= 1 m", ok and honest))
    return goals, rows


# ---------------------------------------------------------------------------------------------- load
def _process_run(scenario_name: str, controller: str, out: Path, rtf: float | None, duration: float) -> dict:
    claimed, fds = claim()
    run_dir = out / f"{scenario_name}_{controller}_{'rtf' + str(rtf) if rtf else 'lockstep'}"
    args = [sys.executable, str(SCRIPTS / "run_mission.py"), "--scenario", scenario_name, "--controller", controller,
            "--duration", str(duration), "--out", str(run_dir), "--processes", *claimed]
    if rtf:
        args += ["--rtf", str(rtf)]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain()))
    done = subprocess.run(args, capture_output=True, text=True, env=env, pass_fds=fds, timeout=1800)
    bag = next(run_dir.glob("*/bag_*"), None)
    metrics = next(run_dir.glob("*/metrics.json"), None)
    health = json.loads(metrics.read_text())[controller] if metrics else {}
    return {"code": done.returncode, "bag": bag, "health": health, "stderr": done.stderr[-500:]}


def section_load(out: Path) -> list[tuple]:
    goals, rows = [], []
    for scenario_name in ("mc_depth_step", "nav_lawnmower"):
        for controller in ("mpc", "gs"):
            quiet = _process_run(scenario_name, controller, out / "quiet", None, 60.0)
            with cpu_hogs():
                loaded = _process_run(scenario_name, controller, out / "loaded", 1.0, 60.0)
            if quiet["bag"] is None or loaded["bag"] is None:
                goals.append((f"load: {scenario_name} {controller} flown", None, "a bag", False))
                continue
            _, dz, dtheta = deviation(truth_track(loaded["bag"]), truth_track(quiet["bag"]))
            h = loaded["health"]
            safe = h.get("health_safe_command_s", 0.0) or 0.0
            flown = dz <= 0.05 and dtheta <= 0.05 and safe == 0
            honest = flown == (loaded["code"] == 0)  # anything less is counted and exits non-zero
            rows.append({"scenario": scenario_name, "controller": controller, "exit": loaded["code"],
                         "depth_vs_quiet_m": round(dz, 4), "pitch_vs_quiet_rad": round(dtheta, 4),
                         "health": {k: v for k, v in h.items() if k.startswith("health_")}})
            print(f"  {scenario_name} {controller}: depth {dz:.4f} m, pitch {dtheta:.4f} rad off the quiet run; "
                  f"safe command {safe:g} s; dropped {h.get('health_commands_dropped')}, refused ahead "
                  f"{h.get('health_samples_refused_ahead')}; exit {loaded['code']}", flush=True)
            goals.append((f"load 8, --processes --rtf 1: {scenario_name} {controller} flown (depth <= 0.05 m, "
                          "pitch <= 0.05 rad, no safe command; else non-zero)", round(dz, 4),
                          "flown, exit 0", flown and honest))
    return goals, rows


# ---------------------------------------------------------------------------------------------- startup
def section_startup(out: Path) -> list[tuple]:
    import itertools

    from infante_missions.scenario import load_scenario, stack_parameters
    from infante_missions.stack import stop_processes
    from infante_ros.status_file import read_status_file

    goals, rows = [], []
    plan = stack_parameters(load_scenario("seed_mpc_pulse"), "gs", str(out / "bag"))
    claimed, fds = claim()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain()))
    with cpu_hogs():
        for n, order in enumerate(itertools.permutations(("sim", "gs", "guidance", "recorder"))):
            status = out / f"order{n}.json"
            params = {k: dict(v) for k, v in plan.items()}
            params["sim"].update(duration_s=5.0, wait_for_subscribers=0, status_file=str(status))
            params["recorder"]["bag"] = str(out / f"bag{n}")
            procs = {}
            try:
                for name in order:
                    args = [sys.executable, str(SCRIPTS / "start_node.py"), name, *claimed]
                    for key, value in params[name].items():
                        args += ["--param", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
                    procs[name] = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL,
                                                   stderr=subprocess.DEVNULL, pass_fds=fds)
                    time.sleep(1.0)
                code = procs["sim"].wait(timeout=600)
            finally:
                stop_processes(procs.values(), timeout_s=30.0)
            s = read_status_file(status)
            rows.append({"order": order, "exit": code, **{k: s.get(k) for k in (
                "applied_commands", "missed_commands", "dropped_commands_during_run", "safe_command_episodes")}})
            print(f"  {' -> '.join(order):38s} exit {code}, applied {s.get('applied_commands')}, missed "
                  f"{s.get('missed_commands')}, dropped {s.get('dropped_commands_during_run')}", flush=True)
    flown = sum(1 for r in rows if r["exit"] == 0)
    clean = sum(1 for r in rows if r["dropped_commands_during_run"] == 0 and r["missed_commands"] == 0)
    goals.append(("start-up by hand, 24 orders at a load of 8: every one flies", flown, "24", flown == 24))
    goals.append(("start-up by hand: no first command dropped, none missed", clean, "24", clean == 24))
    return goals, rows


# ---------------------------------------------------------------------------------------------- sigint
def _sweep_commands(workdir: Path) -> dict[str, list[str]]:
    bag = workdir / "sweep_bag"
    return {
        "run_mission.py": ["--scenario", "mc_depth_step", "--controller", "mpc", "--out", str(workdir / "m")],
        "start_node.py": ["guidance"],
        "inspect_bag.py": ["info", str(bag)],
        "linearize.py": ["--table"],
        "review_design.py": ["--quick", "--json", str(workdir / "r.json")],
        "navigation_goals.py": ["--seeds", "1", "--workers", "1"],
        "noisy_paths.py": ["--scenarios", "circle_depth", "--laws", "alos", "--controllers", "mpc"],
        "robustness.py": ["--runs", "2", "--no-report", "--no-progress", "--out", str(workdir / "c")],
        "bench.py": ["nav"],
        "design_gs.py": ["--out", str(workdir / "bank.json")],
        "turning_circle.py": [],
        "echo_messages.py": ["--seconds", "5"],
        "foxglove_layout.py": ["--stdout"],
        "mutants.py": ["--list"],
        "integrity_goals.py": ["badinput"],
    }


def _descendants(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        parent = todo.pop()
        try:
            children = Path(f"/proc/{parent}/task/{parent}/children").read_text().split()
        except OSError:
            continue
        for child in map(int, children):
            out.add(child)
            todo.append(child)
    return out


def section_sigint(out: Path) -> list[tuple]:
    goals, rows = [], []
    commands = _sweep_commands(out)
    _make_bag(out / "sweep_bag")
    claimed, fds = claim()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain()))
    tracebacks = bad_codes = orphans = total = 0
    for script, args in commands.items():
        extra = claimed if script in ("run_mission.py", "start_node.py") else []
        for disposition in ("default", "ignored"):
            for delay in (0.05, 0.2, 0.5, 1.0, 2.0, 3.0):
                handler = signal.SIG_IGN if disposition == "ignored" else signal.SIG_DFL
                proc = subprocess.Popen([sys.executable, str(SCRIPTS / script), *args, *extra], env=env,
                                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                        pass_fds=fds if extra else (), cwd=out,
                                        preexec_fn=lambda handler=handler: signal.signal(signal.SIGINT, handler))
                time.sleep(delay)
                family = _descendants(proc.pid)
                proc.send_signal(signal.SIGINT)
                try:
                    err = proc.communicate(timeout=120)[1]
                except subprocess.TimeoutExpired:
                    proc.kill()
                    err = proc.communicate()[1] + "\n(did not end within 120 s of its SIGINT)"
                settle = time.monotonic() + 2.0  # what is still ending on its own (a SIGTERM from its parent's death)
                while time.monotonic() < settle and any(Path(f"/proc/{p}").exists() for p in family):
                    time.sleep(0.1)
                left = [p for p in family if Path(f"/proc/{p}").exists()]
                for p in left:
                    with contextlib.suppress(ProcessLookupError):
                        os.kill(p, signal.SIGKILL)
                traced = "Traceback" in err
                finished = proc.returncode == 0  # it was done before the signal came: nothing to interrupt
                total += 1
                tracebacks += traced
                bad_codes += not (finished or proc.returncode == 130)
                orphans += bool(left)
                rows.append({"script": script, "disposition": disposition, "delay_s": delay,
                             "exit": proc.returncode, "traceback": traced, "left_behind": len(left)})
                if traced or not (finished or proc.returncode == 130) or left:
                    print(f"  {script} {disposition} {delay} s: exit {proc.returncode}, traceback {traced}, "
                          f"{len(left)} left: {err.strip().splitlines()[-1:] }", flush=True)
    print(f"  {total} interrupts: {tracebacks} tracebacks, {bad_codes} exits other than 130 (or 0 for a script "
          f"already done), {orphans} with processes left", flush=True)
    goals += [("SIGINT sweep: tracebacks", tracebacks, "0", tracebacks == 0),
              ("SIGINT sweep: exit 130 (or 0 for one already done)", total - bad_codes, str(total), bad_codes == 0),
              ("SIGINT sweep: no process left behind", orphans, "0", orphans == 0)]
    return goals, rows


def _make_bag(bag: Path) -> None:
    if bag.exists():
        return
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    run_in_process(dataclasses.replace(load_scenario("seed_mpc_pulse"), duration_s=2.0), "mpc", bag,
                   domain_id=domain())


# ---------------------------------------------------------------------------------------------- bad input
BAD_INPUTS = [
    ("design_gs.py", ["--check-step", "nan"], "--check-step"),
    ("test_durations.py", ["/dev/null", "--out", "/proc/x/y"], "--out"),
    ("navigation_goals.py", ["--json", "/proc/x"], "--json"),
    ("noisy_paths.py", ["--crab-bandwidth", "nan"], "--crab-bandwidth"),
    ("echo_messages.py", ["--seconds", "-1"], "--seconds"),
    ("run_mission.py", ["--scenario", "circle_depth", "--domain-id", "233"], "--domain-id"),
    ("start_node.py", ["sim", "--domain-id", "300"], "--domain-id"),
    ("linearize.py", ["--speed", "inf"], "--speed"),
    ("review_design.py", ["--grid-step", "0"], "--grid-step"),
    ("robustness.py", ["--runs", "0"], "--runs"),
    ("turning_circle.py", ["--rudder", "nan"], "--rudder"),
    ("bench.py", ["model", "--json", "/proc/x"], "--json"),
    ("run_mission.py", ["--scenario", "circle_depth", "--rtf", "nan"], "--rtf"),
    ("run_mission.py", ["--scenario", "circle_depth", "--duration", "-5"], "--duration"),
]


def section_badinput(out: Path) -> list[tuple]:
    from infante_missions.stack import die_with_parent

    goals, rows = [], []
    env = dict(os.environ)
    one_line = 0
    for script, args, needle in BAD_INPUTS:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, str(SCRIPTS / script), *args], capture_output=True, text=True,
                              timeout=300, env=env, cwd=out, preexec_fn=die_with_parent)
        took = time.perf_counter() - start
        lines = [line for line in done.stderr.strip().splitlines() if not line.startswith("[")]
        ok = done.returncode == 2 and len(lines) == 1 and needle in lines[0] and "Traceback" not in done.stderr \
            and took < 30.0
        one_line += ok
        rows.append({"script": script, "args": args, "exit": done.returncode, "lines": lines, "seconds": took})
        print(f"  {'ok    ' if ok else 'WRONG '} {script} {' '.join(args)}: exit {done.returncode} in {took:.1f} s: "
              f"{lines[-1] if lines else '(nothing)'}", flush=True)
    goals.append(("bad input: one line, exit 2, before any work", one_line, str(len(BAD_INPUTS)),
                  one_line == len(BAD_INPUTS)))
    return goals, rows


# ---------------------------------------------------------------------------------------------- sockets
def section_sockets(out: Path) -> list[tuple]:
    import ipaddress

    sys.path.insert(0, str(REPO / "tests"))
    from test_sockets import sockets_of

    claimed, fds = claim()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain()))
    run = subprocess.Popen([sys.executable, str(SCRIPTS / "run_mission.py"), "--scenario", "mc_depth_step",
                            "--controller", "mpc", "--processes", "--rtf", "1", "--out", str(out / "s"), *claimed],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, pass_fds=fds)
    time.sleep(20.0)
    family = _descendants(run.pid) | {run.pid}
    outside, seen = [], 0
    for pid in family:
        try:
            addresses = sockets_of(pid)
        except OSError:
            continue
        seen += len(addresses)
        outside += [(pid, a) for a in addresses
                    if not (ipaddress.ip_address(a.rsplit(":", 1)[0].strip("[]")).is_loopback
                            or ipaddress.ip_address(a.rsplit(":", 1)[0].strip("[]")).is_multicast)]
    run.send_signal(signal.SIGINT)
    run.wait(timeout=120)
    print(f"  {len(family)} processes, {seen} sockets, off the loopback: {outside or 'none'}", flush=True)
    return [("sockets of a process-per-node run off the loopback", len(outside), "0", not outside and seen > 0)], \
        [{"processes": len(family), "sockets": seen, "outside": outside}]


def main(argv: list[str] | None = None) -> int:
    if argv is None and len(sys.argv) > 1 and sys.argv[1] == "--attacker":
        return attacker(sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5]))
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sections", nargs="*", default=[], help=f"which ({', '.join(SECTIONS)}; default all)")
    parser.add_argument("--json", help="write the goals and every run's figures here")
    parser.add_argument("--docs", action="store_true", help="also write docs/results/integrity.md")
    args = parser.parse_args(argv)
    unknown = [name for name in args.sections if name not in SECTIONS]
    if unknown:
        parser.error(f"no section {unknown[0]!r} (choose from {', '.join(SECTIONS)})")
    if problem := output_file_problem(args.json, "--json"):
        print(f"integrity_goals.py: {problem}", file=sys.stderr)
        return 2
    configure_ros_environment(None)
    chosen = args.sections or list(SECTIONS)
    goals, details = [], {}
    with tempfile.TemporaryDirectory(prefix="infante-integrity-") as tmp:
        for name in chosen:
            print(f"{name}:", flush=True)
            out = Path(tmp) / name
            out.mkdir()
            started = time.perf_counter()
            section_goals, rows = globals()[f"section_{name}"](out)
            goals += section_goals
            details[name] = {"rows": rows, "wall_s": round(time.perf_counter() - started, 1)}
    print("\nissue 40's goals:")
    for label, value, bound, met in goals:
        print(f"  {'met   ' if met else 'MISSED'} {label}: {value} (goal {bound})")
    if args.json:
        Path(args.json).write_text(json.dumps({"goals": [{"goal": g[0], "value": g[1], "bound": g[2], "met": g[3]}
                                                         for g in goals], "sections": details},
                                              indent=1, default=str) + "\n", encoding="utf-8")
    if args.docs:
        from _results import goals_table, write_results

        walls = ", ".join(f"{name} {details[name]['wall_s']:.0f} s" for name in chosen)
        body = (f"Sections: {walls} of wall time. Every run is described in `integrity_goals.py`'s docstring; "
                "`--json` keeps each run's figures.\n\n" + goals_table(goals))
        command = " ".join(["scripts/integrity_goals.py", *args.sections, "--docs"])
        print(f"wrote {write_results('integrity.md', 'Integrity goals', command, body)}")
    return 0 if all(g[3] for g in goals) else 1


if __name__ == "__main__":
    exit_with(main)
