"""Run the whole stack for one scenario and one controller: in this process, or a process per node.

:func:`run_in_process` builds the nodes (simulator, guidance, controller, recorder) on one
context and executor, spins until the simulator reaches the scenario's end, and finishes the
bag. :func:`run_processes` starts each node as its own process and waits for the simulator's.
Both end when the sim time does, however long that takes; a stall (no progress for
:data:`STALL_S` of wall time) is what stops them early, and says so. Used by the mission
runner, the end-to-end tests and the stack benchmark.

Executor: ``EventsExecutor`` by default (rclpy's experimental events-based executor: it
dispatches from the middleware's events instead of rebuilding a wait set per spin, about
3-4x faster per message here; it ignores callback groups, which this stack does not use).
``"single"`` selects the SingleThreadedExecutor.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from infante_bag.recorder_node import RecorderNode
from infante_missions.scenario import Scenario, run_topics, stack_parameters
from infante_missions.verdict import RunHealth
from infante_ros.spin import WallChunkSpinner, long_lived_frozen
from infante_ros.status_file import read_status_file
from infante_sim.sim_node import SimNode

#: Wall time without progress of sim time after which a run is stalled and stops [s].
STALL_S = 30.0
#: Wall time the executor spins in its own loop between two looks at the run (stall, stop request,
#: recorder) [s]: :class:`infante_ros.spin.WallChunkSpinner`.
SPIN_CHUNK_S = 0.05


@dataclasses.dataclass
class StackResult:
    """What one run did: times [s], counts, and whether it ran to the scenario's end.

    ``completed`` is False when the run stopped early or lost its vehicle; ``stop_reason`` then
    says why (the wall deadline, a stop request, a diverged simulation, interference on the
    graph, the vehicle out of its envelope: ``lost``). ``late_steps`` counts the controller's
    steps on a measurement older than one control period.
    """

    scenario: str
    controller: str
    bag: Path | None
    sim_time_s: float
    wall_time_s: float
    steps: int
    diverged: str
    recorded: dict[str, int]
    missed_commands: int
    rejected_commands: int
    completed: bool = True
    stop_reason: str = ""
    lost: str = ""
    late_steps: int = 0
    #: what the nodes counted about the run (dropped and missed commands, the safe command, refused samples)
    health: RunHealth = dataclasses.field(default_factory=RunHealth)
    #: with ``keep_series``: the recorded series topics' messages (load_series(bag, raw=...)); else None
    raw: dict | None = dataclasses.field(default=None, repr=False)

    @property
    def degraded(self) -> bool:
        """The run flew but not as asked (the safe command flew, commands were missed or dropped)."""
        return bool(self.health.degraded_reasons)

    @property
    def real_time_factor(self) -> float:
        """Sim seconds per wall second of the run."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def _overrides(values: dict) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


def make_nodes(scenario: Scenario, controller: str, bag: Path | None, context: Context,
               sim_overrides: dict | None = None, compression: str = "zstd", live: dict | None = None,
               namespace: str = "", fleet=None, guidance_overrides: dict | None = None) -> dict:
    """The run's nodes, created on ``context`` (not spun).

    ``sim_overrides`` change simulator parameters; ``live`` ({"port": int, "host": str}) adds the
    Foxglove live view; ``namespace`` (``/infante_1``) puts every node in a vehicle's namespace, as
    ``--ros-args -r __ns:=/infante_1`` does (its topics ``/infante_1/...``, its frames
    ``infante_1/odom`` and ``infante_1/base_link`` under a shared ``map``); ``fleet``, a
    :class:`infante_sim.fleet_lockstep.FleetLockstep`: the simulator is one member of a fleet run;
    ``guidance_overrides``: guidance node parameters beyond the scenario's (a fleet's ``formation_speed_input``).
    """
    ns = {"namespace": namespace} if namespace else {}
    plan = stack_parameters(scenario, controller, str(bag) if bag is not None else None, compression)
    plan["sim"].update(sim_overrides or {})
    if plan["sim"].get("mode") == "paced" and "recorder" in plan:
        plan["recorder"]["log_time"] = "receive"  # paced: the sim time the message was received
    sim_time = [Parameter("use_sim_time", value=True)]
    nodes: dict = {}
    if "recorder" in plan:
        nodes["recorder"] = RecorderNode(context=context, **ns,
                                         parameter_overrides=sim_time + _overrides(plan["recorder"]))
    if controller == "open_loop":
        from infante_control.nodes.open_loop_node import OpenLoopNode

        nodes["controller"] = OpenLoopNode(context=context, **ns,
                                           parameter_overrides=sim_time + _overrides(plan["open_loop"]))
    else:
        from infante_control.nodes.guidance_node import GuidanceNode

        nodes["guidance"] = GuidanceNode(context=context, **ns, parameter_overrides=sim_time + _overrides(
            dict(plan["guidance"], **(guidance_overrides or {}))))
        if controller == "mpc":
            from infante_control.nodes.mpc_node import MpcNode

            nodes["controller"] = MpcNode(context=context, **ns, parameter_overrides=sim_time + _overrides(plan["mpc"]))
        else:
            from infante_control.nodes.gs_node import GsNode

            nodes["controller"] = GsNode(context=context, **ns, parameter_overrides=sim_time + _overrides(plan["gs"]))
    if live is not None:
        from infante_bag.live_view import LiveViewNode

        live = {"topics": run_topics(scenario, controller), **live}  # what the run publishes, unless told
        nodes["live"] = LiveViewNode(context=context, **ns, parameter_overrides=sim_time + _overrides(live))
    if "nav" in plan:
        from infante_nav.nav_node import NavNode

        nodes["nav"] = NavNode(context=context, **ns, parameter_overrides=sim_time + _overrides(plan["nav"]))
    nodes["sim"] = SimNode(fleet=fleet, context=context, **ns, parameter_overrides=_overrides(plan["sim"]))
    return nodes


def share_sim_clock(nodes: list) -> None:
    """One /clock subscription for every node of this process that runs on sim time (the first one's).

    Each rclpy node with ``use_sim_time`` subscribes to /clock for itself: in one process that is
    one more delivery of every 0.01 s tick per node, and one more callback, to set the same time.
    Here the others' clocks are attached to the first node's time source instead (rclpy's
    ``TimeSource.attach_clock``, as a node attaches its own): they read the same sim time, set
    by the same message, before any other message of the instant is handled.
    """
    on_sim_time = [n for n in nodes if n.get_parameter("use_sim_time").value]
    if len(on_sim_time) < 2:
        return
    source = on_sim_time[0]._time_source
    for node in on_sim_time[1:]:
        node._time_source.detach_node()  # its /clock subscription goes
        source.attach_clock(node.get_clock())


def run_in_process(scenario: Scenario, controller: str, bag: Path | None, executor: str = "events",
                   domain_id: int | None = None, progress: Callable[[float], None] | None = None,
                   should_stop: Callable[[], bool] | None = None, timeout_s: float | None = None,
                   sim_overrides: dict | None = None, compression: str = "zstd",
                   live: dict | None = None, stall_s: float = STALL_S, keep_series: bool = False,
                   namespace: str = "") -> StackResult:
    """Run one scenario with one controller; returns counts and timing. The bag is always finished.

    ``compression``: the bag's MCAP chunk compression (``zstd``, ``lz4`` or ``none``); ``live``
    ({"port": int, "host": str}): serve the run to Foxglove over WebSocket while it runs.

    A run ends when its sim time does, however long that takes on a slow or loaded machine; what
    stops it early is a stall: no progress of sim time for ``stall_s`` of wall time (the start-up
    included), said in ``stop_reason``. ``timeout_s`` adds a wall deadline only when given.
    ``keep_series``: the recorder also keeps the report's topics in memory (``StackResult.raw``), so
    that the report need not read the bag back (None when the recorder failed or kept too much).
    ``namespace``: the stack as one vehicle of a fleet (see :func:`make_nodes`).
    """
    from rclpy.experimental import EventsExecutor

    from infante_bag.bag_reader import SERIES_TOPICS

    context = Context()
    # no rclpy signal handlers: the caller's (a stop request) ends the run and the bag is finished
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    nodes: dict = {}
    result = None
    spinner = (EventsExecutor if executor == "events" else SingleThreadedExecutor)(context=context)
    wall_start = time.perf_counter()
    try:
        nodes = make_nodes(scenario, controller, bag, context, sim_overrides, compression, live, namespace)
        if keep_series and "recorder" in nodes and not namespace:
            nodes["recorder"].keep(SERIES_TOPICS)
        share_sim_clock(list(nodes.values()))
        for node in nodes.values():
            spinner.add_node(node)
        sim = nodes["sim"]
        deadline = time.monotonic() + timeout_s if timeout_s else math.inf
        progress_at, progress_time = time.monotonic(), -1.0
        while not sim.started and time.monotonic() < min(deadline, progress_at + stall_s):
            spinner.spin_once(timeout_sec=0.05)
        chunks = WallChunkSpinner(spinner, sim, SPIN_CHUNK_S)
        with long_lived_frozen():  # the nodes, kernels and modules out of the full collections while it flies
            wall_start = time.perf_counter()
            last_report = 0.0
            stop_reason = "" if sim.started else f"the simulator did not start within {stall_s:g} s of wall time"
            intruded = ""
            while not sim.finished and not stop_reason:
                now = time.monotonic()
                if sim.sim.time > progress_time:
                    progress_at, progress_time = now, sim.sim.time
                elif now - progress_at > stall_s:
                    holding = " (holding at t = 0 for the first command)" if sim.first_command_pending else ""
                    stop_reason = (f"stalled: sim time stayed at {sim.sim.time:.2f} s of {scenario.duration_s:g} s "
                                   f"for {stall_s:g} s of wall time{holding}")
                    break
                if now >= deadline:
                    stop_reason = (f"wall deadline of {timeout_s:.0f} s reached at sim time {sim.sim.time:.2f} s "
                                   f"of {scenario.duration_s:g} s")
                    break
                if should_stop is not None and should_stop():
                    stop_reason = f"stopped on request at sim time {sim.sim.time:.2f} s"
                    break
                intruded = _interference(nodes)
                if intruded:
                    stop_reason = intruded
                    break
                if "recorder" in nodes and nodes["recorder"].failure:
                    stop_reason = f"the recorder stopped at sim time {sim.sim.time:.2f} s: {nodes['recorder'].failure}"
                    break
                chunks.spin_chunk()
                if progress is not None and sim.sim.time - last_report >= 1.0:
                    last_report = sim.sim.time
                    progress(sim.sim.time)
        wall = time.perf_counter() - wall_start
        chunks.close()
        # let the last command and status reach the recorder
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            spinner.spin_once(timeout_sec=0.02)
        if stop_reason and stop_reason == intruded:  # the intruder named once the graph knows its node (a few s)
            named_by = time.monotonic() + INTRUDER_NAME_WAIT_S
            while "not yet named" in (_interference(nodes) or "") and time.monotonic() < named_by:
                spinner.spin_once(timeout_sec=0.05)
            stop_reason = _interference(nodes) or stop_reason
        recorder = nodes.get("recorder")
        control = nodes.get("controller")
        health = RunHealth.from_counts(sim.status(), control.status() if hasattr(control, "status") else {})
        result = StackResult(
            scenario=scenario.name, controller=controller, bag=bag, sim_time_s=sim.sim.time, wall_time_s=wall,
            steps=sim.sim.steps, diverged=sim.diverged,
            recorded=dict(recorder.received) if recorder is not None else {},
            missed_commands=sim.missed_commands, rejected_commands=sim.sim.rejected_commands,
            completed=not (stop_reason or sim.diverged or sim.interference or sim.lost),
            stop_reason=stop_reason or sim.lost or sim.interference or sim.diverged, lost=sim.lost,
            late_steps=getattr(nodes.get("controller"), "late_steps", 0), health=health)
        return result
    finally:
        recorder = nodes.get("recorder")
        if recorder is not None:
            recorder.close()  # what was pending is written (and kept) first
            if result is not None and keep_series:
                result.raw = recorder.kept if not recorder.failure else None
        if "live" in nodes:
            nodes["live"].close()
        spinner.shutdown()
        for node in nodes.values():
            node.destroy_node()
        rclpy.try_shutdown(context=context)


#: How long a run stopped by an intruder waits for the graph to name the intruder's node [s].
INTRUDER_NAME_WAIT_S = 5.0


def stop_processes(procs, timeout_s: float) -> None:
    """SIGINT to every process still running, then wait ``timeout_s`` [s] for each; kill what is still there."""
    procs = list(procs)
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    for proc in procs:
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()


def _interference(nodes: dict) -> str:
    """The first node's ``interference`` (a second publisher on one of its inputs), named; "" for none."""
    for name, node in nodes.items():
        reason = getattr(node, "interference", "")
        if reason:
            return f"{name}: {reason}"
    return ""


def _last_error(log: Path) -> str:
    """The last ERROR line of a node's log (else its last line), without the logger's prefix."""
    try:
        lines = [line.strip() for line in log.read_text(encoding="utf-8", errors="replace").splitlines()
                 if line.strip()]
    except OSError as exc:
        return f"(its log {log} cannot be read: {exc})"
    errors = [line for line in lines if "[ERROR]" in line]
    line = (errors or lines or ["(no output)"])[-1]
    return line.split("]: ", 1)[-1] if "]: " in line else line


#: Wall time a process-per-node run gives its nodes to come up, join and answer the first instant [s]
#: (a loaded machine imports and loads the compiled kernels slowly; the stall timer starts after it).
START_S = 180.0


def die_with_parent() -> None:  # pragma: no cover - runs in the child, between fork and exec
    """The child gets SIGTERM when the process that started it dies, however it dies (Linux's PR_SET_PDEATHSIG)."""
    import ctypes

    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
    except OSError:
        pass


def run_processes(scenario: Scenario, controller: str, bag: Path, launcher: Path, domain_id: int | None = None,
                  rtf: float | None = None, should_stop: Callable[[], bool] | None = None,
                  compression: str = "zstd", live: dict | None = None, stall_s: float = STALL_S,
                  sim_overrides: dict | None = None, start_s: float = START_S) -> StackResult:
    """Each node its own process (``launcher``: scripts/start_node.py), DDS between them; waits for the simulator.

    Every node's output goes to ``<bag's directory>/logs/<controller>_<node>.log`` (a file, never an
    unread pipe: a node that logs 64 KiB into a pipe nobody reads blocks). The simulator and the
    controller keep status files beside them (:mod:`infante_ros.status_file`): the run's progress is
    the simulator's sim time there, and its counts are the run's :class:`RunHealth`. The nodes have
    ``start_s`` of wall time to come up and answer the first instant (the simulator holds at t = 0
    until then); from then on no progress of sim time for ``stall_s`` stops the run as stalled. A
    node that exits early raises RuntimeError naming it and its last error line. Every node gets
    SIGTERM if this process dies, however (PR_SET_PDEATHSIG), so none outlives the run.
    """
    plan = stack_parameters(scenario, controller, str(bag), compression)
    plan["sim"].update(sim_overrides or {})
    if live is not None:
        plan["live"] = {"topics": run_topics(scenario, controller), **live}  # what the run publishes, unless told
    if rtf is not None:
        plan["sim"].update(mode="paced", real_time_factor=rtf)
        if "recorder" in plan:
            plan["recorder"]["log_time"] = "receive"
    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Path] = {}
    log_dir = Path(bag).parent / "logs"
    log_dir.mkdir(exist_ok=True)
    status = {key: log_dir / f"{controller}_{key}_status.json" for key in ("sim", "mpc", "gs") if key in plan}
    for key, path in status.items():
        path.unlink(missing_ok=True)
        plan[key]["status_file"] = str(path)
    # the nodes share this run's claim on the domain (an inherited descriptor of its lock file): each knows the
    # run has looked at the domain and holds it, and need not look for a second stack itself (4 s)
    from infante_ros.discovery import claim_fd

    claim = claim_fd(int(env.get("ROS_DOMAIN_ID", "-1") or -1))
    claimed = ["--domain-lock-fd", str(claim)] if claim is not None else []

    def launch(node: str, params: dict) -> subprocess.Popen:
        args = [sys.executable, str(launcher), node, *claimed]
        for key, value in params.items():
            args += ["--param", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
        logs[node] = log_dir / f"{controller}_{node}.log"
        with open(logs[node], "wb") as log:
            return subprocess.Popen(args, env=env, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                    preexec_fn=die_with_parent, pass_fds=(claim,) if claim is not None else ())

    start = time.perf_counter()
    stop_reason, sim_rc = "", None
    try:
        for key in ("recorder", "live", "nav", "guidance", "open_loop", "mpc", "gs"):
            if key in plan:
                procs[key] = launch(key, plan[key])
        procs["sim"] = launch("sim", plan["sim"])
        began = time.monotonic()
        progress_at, progress_time, running = began, -1.0, False
        while procs["sim"].poll() is None:
            time.sleep(0.2)
            now = time.monotonic()
            if should_stop is not None and should_stop():
                stop_reason = "stopped on request"
                break
            state = read_status_file(status["sim"])
            if not running:
                running = bool(state.get("started")) and not state.get("holding_for_first_command")
                if running:
                    progress_at = now
                elif now - began > start_s:
                    what = ("holding at t = 0: no controller answered its first instant" if state.get("started")
                            else "waiting for its readers (the controller, guidance and recorder)")
                    stop_reason = f"the run did not start within {start_s:g} s of wall time: the simulator was {what}"
                    break
            else:
                sim_time = float(state.get("sim_time_s", progress_time))
                if sim_time > progress_time:
                    progress_at, progress_time = now, sim_time
                elif now - progress_at > stall_s:
                    stop_reason = f"stalled: sim time stayed at {progress_time:.2f} s for {stall_s:g} s of wall time"
                    break
            ended = [(key, proc.returncode) for key, proc in procs.items() if key != "sim" and proc.poll() is not None]
            for key, code in ended:
                if code == 3:  # it stopped on interference (a second publisher on one of its inputs): named
                    stop_reason = f"{key}: {_last_error(logs[key])}"
                    break
                raise RuntimeError(f"node '{key}' exited early (code {code}): "
                                   f"{_last_error(logs[key])} (log: {logs[key]})")
            if stop_reason:
                break
        wall = time.perf_counter() - start
        if not stop_reason:
            sim_rc = procs["sim"].wait(timeout=10)
    finally:
        stop_processes(procs.values(), timeout_s=20.0)
    lost = ""
    if sim_rc == 3:  # the vehicle left its envelope, or the graph showed interference: the run failed
        lost = stop_reason = _last_error(logs["sim"])
    elif sim_rc not in (0, None):
        raise RuntimeError(f"the simulator process failed (code {sim_rc}): {_last_error(logs['sim'])} "
                           f"(log: {logs['sim']})")
    final = read_status_file(status["sim"])
    health = RunHealth.from_counts(final, read_status_file(status[controller]) if controller in status else {})
    return StackResult(scenario=scenario.name, controller=controller, bag=bag,
                       sim_time_s=float(final.get("sim_time_s", math.nan)), wall_time_s=wall,
                       steps=int(final.get("steps", 0)), diverged=str(final.get("diverged") or ""), recorded={},
                       missed_commands=health.commands_missed, rejected_commands=health.commands_rejected,
                       completed=not stop_reason, stop_reason=stop_reason, lost=lost, health=health,
                       late_steps=health.late_steps)
