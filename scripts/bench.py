#!/usr/bin/env python3
"""Benchmarks of the INFANTE stack. Figures are printed; --json FILE writes them too.

  bench.py model   model_steps_per_s (the compiled RK4 step at 0.01 s, arrays in and out),
                   model_steps_per_s_python (the Python reference, lists), model_speedup_vs_python (same
                   run), and _in_simulator: the compiled step as Simulator.step calls it (the state a list,
                   converted each step),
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

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import configure_ros_environment, exit_with, output_file_problem  # noqa: E402


def bench_model(seconds: float = 2.0) -> dict:
    import numpy as np

    from infante_sim.compiled_model import CompiledInfanteModel, rk4_step
    from infante_sim.linearize import trimmed_state
    from infante_sim.model import InfanteModel
    from infante_sim.params import load_parameters

    reference = InfanteModel(load_parameters())
    compiled = CompiledInfanteModel(reference)
    x0 = trimmed_state(reference.params, 2.0, depth=20.0)
    command = [0.05, -0.05, 0.1, 150.0]
    current = [0.0, 0.0, 0.0]

    def python_steps(x):
        for _ in range(1000):
            x = reference.step(x, command, 0.01)
        return x

    def compiled_steps(x):  # as Simulator.step calls it: the state a list, the held command and current arrays
        c, held, water = compiled.coefficients, np.array(command), np.array(current)
        for _ in range(1000):
            x = rk4_step(np.array(x), held, 0.01, water, 1, c).tolist()
        return x

    def kernel_steps(x):  # the compiled step alone: the state an array in and out
        c, held, water, state = compiled.coefficients, np.array(command), np.array(current), np.array(x)
        for _ in range(1000):
            state = rk4_step(state, held, 0.01, water, 1, c)
        return state.tolist()

    rates = {}
    for name, steps_of in (("python", python_steps), ("compiled", compiled_steps), ("kernel", kernel_steps)):
        x, steps, start = list(x0), 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            x = steps_of(x)
            steps += 1000
        rates[name] = steps / (time.perf_counter() - start)
    return {"model_steps_per_s": round(rates["kernel"], 1), "model_steps_per_s_python": round(rates["python"], 1),
            "model_speedup_vs_python": round(rates["kernel"] / rates["python"], 1),
            "model_steps_per_s_in_simulator": round(rates["compiled"], 1),
            "model_speedup_vs_python_in_simulator": round(rates["compiled"] / rates["python"], 1),
            "model_rtf_at_10ms": round(rates["compiled"] * 0.01, 1), **_model_first_call()}


def _model_first_call() -> dict:
    """The compiled plant's first call in a fresh process: with an empty numba cache, then with the cache."""
    import os
    import subprocess
    import tempfile

    code = "from infante_sim.compiled_model import compile_seconds; print(compile_seconds())"
    out = {}
    with tempfile.TemporaryDirectory() as empty:
        for key, extra in (("model_compile_s", {"NUMBA_CACHE_DIR": empty}), ("model_cache_load_s", {})):
            env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"} | extra
            done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
            if done.returncode != 0:
                raise RuntimeError(done.stderr[-2000:])
            out[key] = round(float(done.stdout.split()[-1]), 3)
    return out


_DOMAIN: list[int] = []


def _domain() -> int:
    """A DDS domain no other run is on (picked once per bench run)."""
    if not _DOMAIN:
        from infante_ros.discovery import pick_domain

        _DOMAIN.append(pick_domain())
    return _DOMAIN[0]


def bench_sim_node(sim_seconds: float = 60.0, executor_name: str = "single") -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from infante_control.nodes.open_loop_node import OpenLoopNode
    from infante_sim.sim_node import SimNode

    context = Context()
    rclpy.init(context=context, domain_id=_domain())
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


def _pulse_run(autopilot, duration: float = 110.0):
    from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
    from infante_missions.closed_loop import run
    from infante_sim.params import load_parameters
    from infante_sim.simulator import Simulator

    sim = Simulator(load_parameters(), dt=0.01, initial_depth=10.0)
    guidance = Guidance(DepthProfile("pulse", depth_m=10.0, amplitude_m=8.0, start_s=10.0, period_s=100.0),
                        SpeedProfile(2.0), None, 0.0)
    return run(sim, autopilot, guidance, duration)


def _with_qp_form(preset, form: str):
    import dataclasses

    return dataclasses.replace(preset, vertical=dataclasses.replace(preset.vertical, qp_form=form),
                               heading=dataclasses.replace(preset.heading, qp_form=form))


def _with_solver(preset, solver: str):
    import dataclasses

    return dataclasses.replace(preset, vertical=dataclasses.replace(preset.vertical, qp_solver=solver),
                               heading=dataclasses.replace(preset.heading, qp_solver=solver))


def bench_mpc() -> dict:
    """Closed-loop runs of the pulse case (deterministic, so they pose the same QPs): timed and
    untouched ones, one recording every vertical QP for the cvxpy baseline and the accuracy
    check, and timed ones with the sparse QP form for comparison."""
    import numpy as np
    import scipy.sparse as sp

    from infante_control.mpc.autopilot import MpcAutopilot, load_preset
    from infante_sim.params import load_parameters

    params = load_parameters()
    tuned = load_preset("tuned")

    def timed_run(preset):
        autopilot = MpcAutopilot(params, preset)
        vertical_times = []
        original_step = autopilot.vertical.step

        def step(*a, **k):  # outside the timed region: solve_time_us is taken inside LinearMpc.step
            result = original_step(*a, **k)
            vertical_times.append(result.solve_time_us)
            return result

        autopilot.vertical.step = step
        out = _pulse_run(autopilot)
        return np.asarray(out["status"]["solve_time_us"]), np.asarray(vertical_times), out

    timed_run(tuned)  # warm-up, discarded: first-call costs (allocations, caches) are not the step's
    # Three identical runs; the figures are those of the least disturbed one (lowest median), as
    # timeit does: on a shared machine, slower repeats measure the neighbours, not the code.
    # Every run's p99 is printed too.
    runs = [timed_run(tuned) for _ in range(3)]
    whole, ours, out = min(runs, key=lambda r: float(np.median(r[0])))
    sparse_whole, _, _ = min((timed_run(_with_qp_form(tuned, "sparse")) for _ in range(3)),
                             key=lambda r: float(np.median(r[0])))
    with_osqp = _with_solver(tuned, "osqp")
    osqp_whole, _, osqp_out = min((timed_run(with_osqp) for _ in range(3)), key=lambda r: float(np.median(r[0])))

    # DAQP (the default): every vertical QP as posed and its applied move, against OSQP at 1e-9 below
    autopilot = MpcAutopilot(params, tuned)
    vertical = autopilot.vertical
    daqp_recorded = []
    solve_daqp = vertical._solve_daqp

    def recording_daqp():
        x, fval, flag, info = solve_daqp()
        H, A = vertical._qp_dense
        daqp_recorded.append((H.copy(), A.copy(), vertical._data_q.copy(), vertical._data_l.copy(),
                              vertical._data_u.copy(), x[:vertical.m].copy() if flag == 1 else None))
        return x, fval, flag, info

    vertical._solve_daqp = recording_daqp
    _pulse_run(autopilot)

    # record every vertical QP (q, l, u) as posed through OSQP, with the matrices it was posed with
    autopilot = MpcAutopilot(params, with_osqp)
    vertical = autopilot.vertical
    recorded, applied = [], []

    class Recording:
        """Forwards to the OSQP extension object, keeping a copy of every QP's data."""

        def __init__(self, ext):
            self._ext = ext

        def update_data_vec(self, q=None, l=None, u=None):  # noqa: E741 - OSQP's names
            matrices = (vertical._P_csc.copy(), vertical._A_csc.copy())
            recorded.append((matrices, q.copy(), l.copy(), u.copy()))
            return self._ext.update_data_vec(q=q, l=l, u=u)

        def solve(self):
            result = self._ext.solve()
            solved = self._ext.info.status_val == vertical._solved_value
            first = slice(vertical._qp_offset, vertical._qp_offset + vertical.m)
            applied.append(self._ext.solution.x[first].copy() if solved else None)
            return result

        def __getattr__(self, name):
            return getattr(self._ext, name)

    vertical._ext = Recording(vertical._ext)
    _pulse_run(autopilot)

    # imported only now: its many objects would slow the timed runs' garbage collections
    import cvxpy as cp

    # the same QPs through cvxpy (parameters for the vectors, OSQP behind it, warm start); one
    # cvxpy problem per distinct pair of matrices (a new one when the speed was rescheduled)
    problems: dict = {}
    baseline = []
    for (P_upper, A), qv, lv, uv in recorded:
        key = (P_upper.data.tobytes(), A.data.tobytes())
        if key not in problems:
            P = (P_upper + sp.triu(P_upper, 1).T).toarray()
            z = cp.Variable(P.shape[0])
            q, lo, hi = cp.Parameter(P.shape[0]), cp.Parameter(A.shape[0]), cp.Parameter(A.shape[0])
            Ad = A.toarray()
            problems[key] = (cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, cp.psd_wrap(P)) + q @ z),
                                        [Ad @ z >= lo, Ad @ z <= hi]), q, lo, hi)
        problem, q, lo, hi = problems[key]
        q.value, lo.value, hi.value = qv, np.maximum(lv, -1e20), np.minimum(uv, 1e20)
        start = time.perf_counter()
        problem.solve(solver="OSQP", warm_start=True, eps_abs=vertical.settings.solver_eps_abs,
                      eps_rel=vertical.settings.solver_eps_rel, polish=False)
        baseline.append((time.perf_counter() - start) * 1e6)
    ratio = float(np.median(baseline) / np.median(ours))

    # accuracy of the tolerance chosen: first input against the same QP solved to 1e-9
    import osqp

    def exact_first_move(P, q, A, lo, hi):
        solver = osqp.OSQP()
        solver.setup(P=sp.triu(sp.csc_matrix(P)).tocsc(), q=q, A=sp.csc_matrix(A), l=lo, u=hi, verbose=False,
                     eps_abs=1e-9, eps_rel=1e-9, max_iter=200000, polishing=True)
        return solver.solve().x[:vertical.m]

    daqp_error = [float(np.max(np.abs(u - exact_first_move(H, q, A, lo, hi))))
                  for H, A, q, lo, hi, u in daqp_recorded[::10] if u is not None]  # every tenth: 1e-9 is slow
    exact_error = []
    reference_solver, reference_key = None, None
    for ((P_upper, A), qv, lv, uv), ours_u in zip(recorded, applied):
        key = (P_upper.data.tobytes(), A.data.tobytes())
        if key != reference_key:
            reference_solver, reference_key = osqp.OSQP(), key
            reference_solver.setup(P=P_upper, q=qv, A=A, l=lv, u=uv, verbose=False, eps_abs=1e-9, eps_rel=1e-9,
                                   max_iter=200000, polishing=True)
        else:
            reference_solver.update(q=qv, l=lv, u=uv)
        exact = reference_solver.solve().x[vertical._qp_offset:vertical._qp_offset + vertical.m]
        if ours_u is not None:
            exact_error.append(float(np.max(np.abs(ours_u - exact))))
    return {"mpc_step_us_p50": round(float(np.percentile(whole, 50)), 1),
            "mpc_step_us_p99": round(float(np.percentile(whole, 99)), 1),
            "mpc_step_us_max": round(float(np.max(whole)), 1),
            "mpc_step_us_p99_of_each_run": [round(float(np.percentile(r[0], 99)), 1) for r in runs],
            "mpc_vertical_step_us_p50": round(float(np.percentile(ours, 50)), 1),
            "mpc_vertical_step_us_p99": round(float(np.percentile(ours, 99)), 1),
            "mpc_sparse_form_step_us_p50": round(float(np.percentile(sparse_whole, 50)), 1),
            "mpc_sparse_form_step_us_p99": round(float(np.percentile(sparse_whole, 99)), 1),
            "mpc_cvxpy_step_us_p50": round(float(np.percentile(baseline, 50)), 1),
            "mpc_baseline_ratio": round(ratio, 1), "mpc_steps": len(ours),
            "mpc_iterations_p99": int(np.percentile(out["status"]["iterations"], 99)),
            "mpc_qp_fallbacks": int(out["metrics"]["fallback_steps"]),
            "mpc_cvxpy_models": len(problems),
            "mpc_osqp_step_us_p50": round(float(np.percentile(osqp_whole, 50)), 1),
            "mpc_osqp_step_us_p99": round(float(np.percentile(osqp_whole, 99)), 1),
            "mpc_osqp_iterations_p99": int(np.percentile(osqp_out["status"]["iterations"], 99)),
            "mpc_input_error_vs_exact_qp_rad_max": float(f"{max(daqp_error):.2e}"),
            "mpc_osqp_input_error_vs_exact_qp_rad_max": float(f"{max(exact_error):.2e}")}


def bench_gs() -> dict:
    import warnings

    import numpy as np

    from infante_control.design.bank_design import design_bank
    from infante_control.scheduled.autopilot import GsAutopilot
    from infante_sim.params import load_parameters

    warnings.filterwarnings("ignore", message="Solution may be inaccurate")
    params = load_parameters()
    out = _pulse_run(GsAutopilot(params))
    steps = out["status"]["solve_time_us"]
    loop = GsAutopilot(params).vertical
    y = np.array([0.1, 0.01, 0.0, 0.02])[:loop.n_meas]  # (its measurements: e_z, e_theta, q, and w when measured)
    loop_times = []
    for k in range(5000):
        start = time.perf_counter()
        loop.step(2.0 + 0.001 * (k % 7), y + 0.001 * (k % 5), (0.1,) * loop.n_int)
        loop_times.append((time.perf_counter() - start) * 1e6)
    start = time.perf_counter()
    design_bank(params, log=lambda *_: None)
    design_s = time.perf_counter() - start
    return {"gs_step_us_p50": round(float(np.percentile(steps, 50)), 1),
            "gs_step_us_p99": round(float(np.percentile(steps, 99)), 1),
            "gs_vertical_loop_us_p50": round(float(np.percentile(loop_times, 50)), 1),
            "gs_design_s": round(design_s, 2)}


def _stack_one(controller: str, executor: str, duration: float, domain_id: int) -> dict:
    """One stack run in this process (called in a child process by bench_stack)."""
    import dataclasses
    import resource
    import tempfile

    from infante_bag.recorder_node import RecorderNode
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    cpu = [0.0]

    def timed(method):
        def wrapper(*args, **kwargs):
            start = time.thread_time()
            try:
                return method(*args, **kwargs)
            finally:
                cpu[0] += time.thread_time() - start
        return wrapper

    RecorderNode._on_message = timed(RecorderNode._on_message)
    RecorderNode._flush = timed(RecorderNode._flush)
    RecorderNode.close = timed(RecorderNode.close)
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=duration)
    with tempfile.TemporaryDirectory() as tmp:
        r = run_in_process(scenario, controller, Path(tmp) / "bag", executor=executor, domain_id=domain_id)
    published = {"/infante/odometry": r.steps + 1, "/infante/depth": r.steps + 1, "/clock": r.steps + 1,
                 "/infante/actuator_state": r.steps + 1}
    dropped = sum(max(0, n - r.recorded.get(topic, 0)) for topic, n in published.items())
    return {"rtf": r.real_time_factor, "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "dropped": dropped, "missed_commands": r.missed_commands,
            "recorder_cpu_ms_per_mission_s": 1000 * cpu[0] / duration}


def _ceiling_one(duration: float, domain_id: int, raw: bool = False) -> dict:
    from bench_ceiling import ceiling

    return ceiling(duration, domain_id, raw)


def _child(call: str) -> dict:
    """``call`` (an expression on this module) in a fresh process; its dict result."""
    import subprocess

    code = (f"import sys, json; sys.path.insert(0, {str(Path(__file__).parent)!r}); import bench; "
            f"print(json.dumps(bench.{call}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=1800)
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-3000:])
    return json.loads(done.stdout.strip().splitlines()[-1])


#: Rounds of (typed ceiling, MPC stack, raw ceiling, GS stack) in bench_stack, and each run's sim time [s].
STACK_ROUNDS, STACK_SECONDS = 3, 300.0


def bench_stack(rounds: int = STACK_ROUNDS, seconds: float = STACK_SECONDS) -> dict:
    """The stacks' RTF and their efficiency against the ceilings: medians over interleaved rounds.

    This machine's speed drifts by tens of percent within a minute (a shared VM); each round runs
    the four back to back, so a ratio is taken within a round, and the median of the rounds'
    ratios is what is printed (every round's ratio is in the JSON too).
    """
    import statistics

    domain = _domain()
    runs: dict[str, list[dict]] = {"ceiling": [], "mpc": [], "raw": [], "gs": []}
    for _ in range(rounds):
        runs["ceiling"].append(_child(f"_ceiling_one({seconds}, {domain})"))
        runs["mpc"].append(_child(f"_stack_one('mpc', 'events', {seconds}, {domain})"))
        runs["raw"].append(_child(f"_ceiling_one({seconds}, {domain}, raw=True)"))
        runs["gs"].append(_child(f"_stack_one('gs', 'events', {seconds}, {domain})"))
    single = _child(f"_stack_one('mpc', 'single', 120.0, {domain})")

    def rtf(kind: str) -> float:
        return round(statistics.median(r["rtf"] for r in runs[kind]), 1)

    def ratios(kind: str, ceiling: str) -> list[float]:
        return [round(a["rtf"] / b["rtf"], 3) for a, b in zip(runs[kind], runs[ceiling])]

    out = {"stack_rtf_mpc": rtf("mpc"), "stack_rtf_gs": rtf("gs"), "stack_ceiling_rtf": rtf("ceiling"),
           "stack_ceiling_raw_rtf": rtf("raw")}
    for key, kind, ceiling in (("stack_efficiency", "mpc", "ceiling"), ("stack_efficiency_gs", "gs", "ceiling"),
                               ("stack_efficiency_vs_raw_ceiling", "mpc", "raw"),
                               ("stack_efficiency_vs_raw_ceiling_gs", "gs", "raw")):
        values = ratios(kind, ceiling)
        out[key] = round(statistics.median(values), 3)
        out[key + "_rounds"] = values
    mpc, gs = runs["mpc"], runs["gs"]
    out.update({
        "recorder_cpu_ms_per_mission_s": round(statistics.median(r["recorder_cpu_ms_per_mission_s"] for r in mpc), 2),
        "stack_peak_rss_mb": round(max(r["peak_rss_mb"] for r in mpc + gs), 1),
        "stack_dropped_messages": sum(r["dropped"] for r in mpc + gs),
        "stack_missed_commands": sum(r["missed_commands"] for r in mpc + gs),
        "stack_rtf_mpc_single_threaded_executor": round(single["rtf"], 1)})
    return out


def _recorded_bag(duration: float, domain_id: int, out: str) -> dict:
    import dataclasses

    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=duration)
    run_in_process(scenario, "mpc", Path(out), domain_id=domain_id)
    return {"bag": out}


def bench_recorder(duration: float = 120.0) -> dict:
    """The zstd level's price: a stack's bag rewritten at levels 1, 3, 6, 19 (size, compression CPU)."""
    import tempfile

    import mcap.writer

    from infante_bag.bag_writer import recover

    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "source"
        _child(f"_recorded_bag({duration}, {_domain()}, {str(source)!r})")
        mcap_file = next(source.glob("*.mcap"))
        levelled = mcap.writer.zstandard
        for level in (1, 3, 6, 19):
            cpu = [0.0]
            inner = levelled.compress

            def timed(data, inner=inner, cpu=cpu):
                start = time.process_time()
                try:
                    return inner(data)
                finally:
                    cpu[0] += time.process_time() - start

            levelled.compress = timed
            target = Path(tmp) / f"level{level}"
            try:
                recover(mcap_file, target, zstd_level=level)
            finally:
                del levelled.compress
            size = sum(f.stat().st_size for f in target.glob("*.mcap"))
            out[f"recorder_kb_per_s_zstd{level}"] = round(size / duration / 1000, 2)
            out[f"recorder_compress_ms_per_mission_s_zstd{level}"] = round(1000 * cpu[0] / duration, 3)
    return out


def bench_demo() -> dict:
    """make demo's command, timed from outside, and its own timing.json."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, str(Path(__file__).parent / "run_mission.py"), "--scenario",
                               "circle_depth", "--controller", "both", "--out", tmp], capture_output=True, text=True,
                              timeout=3600)
        wall = time.perf_counter() - start
        if done.returncode != 0:
            raise RuntimeError(f"the demo exited {done.returncode}: {done.stderr[-2000:]}")
        timing = json.loads(next(Path(tmp).glob("*/timing.json")).read_text(encoding="utf-8"))
    stacks = sum(timing["stack_wall_s"].values())
    return {"demo_wall_s": round(wall, 1), "demo_stacks_wall_s": round(stacks, 1),
            "demo_report_wall_s": timing["report_wall_s"], "demo_report_share": timing["report_share"],
            "demo_wall_over_stacks": round(wall / stacks, 3)}


def bench_campaign(runs: int = 200) -> dict:
    import dataclasses
    import os
    import tempfile

    from infante_missions.campaign import load_campaign
    from infante_missions.campaign_engine import close, open_client, run_campaign, warm_up

    campaign = load_campaign("default")
    campaign = dataclasses.replace(campaign, runs=runs // len(campaign.controllers))
    out: dict = {"campaign_runs": len(campaign.run_keys())}
    for workers, plant in ((1, "compiled"), (2, "compiled"), (2, "python")):
        before = os.environ.get("INFANTE_PLANT")
        os.environ["INFANTE_PLANT"] = plant  # the workers are started now and inherit it
        try:
            client, owned = open_client(None, workers)
        finally:
            os.environ.pop("INFANTE_PLANT") if before is None else os.environ.__setitem__("INFANTE_PLANT", before)
        if plant == "python":
            try:
                warm_up(client)
                with tempfile.TemporaryDirectory() as tmp:
                    outcome = run_campaign(campaign, Path(tmp), client, progress=False)
            finally:
                close(client, owned)
            out["campaign_runs_per_s_2_reference"] = round(outcome.ran / outcome.elapsed_s, 3)
            continue
        try:
            warm_up(client)
            with tempfile.TemporaryDirectory() as tmp:
                outcome = run_campaign(campaign, Path(tmp), client, progress=False)
            if workers == 2:
                start = time.perf_counter()
                client.gather(client.map(_noop, range(500), pure=False))
                out["campaign_noop_task_ms"] = round(1000 * (time.perf_counter() - start) / 500, 3)
        finally:
            close(client, owned)
        busy = sum(outcome.table.column("wall_s").to_pylist())
        out[f"campaign_runs_per_s_{workers}"] = round(outcome.ran / outcome.elapsed_s, 3)
        out[f"campaign_elapsed_s_{workers}"] = round(outcome.elapsed_s, 1)
        out[f"campaign_overhead_ms_per_run_{workers}"] = round(
            1000 * (outcome.elapsed_s * workers - busy) / outcome.ran, 1)
    out["campaign_speedup_2_over_1"] = round(out["campaign_runs_per_s_2"] / out["campaign_runs_per_s_1"], 3)
    out["campaign_10000_runs_h"] = round(10000 / out["campaign_runs_per_s_2"] / 3600, 3)
    out["campaign_speedup_vs_reference"] = round(out["campaign_runs_per_s_2"] / out["campaign_runs_per_s_2_reference"],
                                                 2)
    return out


def bench_nav(seconds: float = 2.0) -> dict:
    """The navigation filter: an IMU prediction and the heading's correction (what every 10 ms costs), per kernel."""
    import numpy as np
    from infante_nav.ekf import FilterNoise, NavigationFilter

    from infante_sim.sensors import load_sensor_parameters

    noise = FilterNoise.from_sensor_parameters(load_sensor_parameters())
    rate, force = np.array([0.001, -0.002, 0.01]), np.array([0.05, 0.0, -9.81])
    rates = {}
    for kind in ("numpy", "compiled"):
        f = NavigationFilter(noise, (0.0, 0.0, 20.0), (2.0, 0.0, 0.0), 0.3, kernel=kind)
        f.predict(0.01, rate, force, 0.0, 0.01)  # the first calls load (or compile) the kernels
        f.correct_heading(0.3)
        steps, start = 1, time.perf_counter()
        while time.perf_counter() - start < seconds:
            for _ in range(500):
                steps += 1
                f.predict(steps * 0.01, rate, force, 0.0, 0.01)
                f.correct_heading(0.3)
        rates[kind] = (steps - 1) / (time.perf_counter() - start)
    return {"ekf_steps_per_s_numpy": round(rates["numpy"], 1), "ekf_steps_per_s": round(rates["compiled"], 1),
            "ekf_speedup_vs_numpy": round(rates["compiled"] / rates["numpy"], 1)}


def _noop(i: int) -> int:
    return i


SECTIONS = {
    "model": lambda: {**bench_model(), **bench_sim_node(), **bench_sim_node(executor_name="events")},
    "mpc": bench_mpc,
    "gs": bench_gs,
    "nav": bench_nav,
    "stack": bench_stack,
    "recorder": bench_recorder,
    "campaign": bench_campaign,
    "demo": bench_demo,
}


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
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("section", choices=[*SECTIONS, "all"])
    parser.add_argument("--json", metavar="FILE")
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
        figures = SECTIONS[args.section]()
        for key, value in figures.items():
            print(f"{key:32s} {value}", flush=True)
        results.update(figures)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    exit_with(main)
