"""The plant: compiled and Python steps, the first call (compile, cache), the simulator node in lockstep."""

from __future__ import annotations

import sys
import time

from benchmarks.common import domain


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
    flat = np.zeros(11)  # the waves' inputs on a flat sea

    def python_steps(x):
        for _ in range(1000):
            x = reference.step(x, command, 0.01)
        return x

    def compiled_steps(x):  # as Simulator.step calls it: the state a list, the held command and current arrays
        c, held, water = compiled.coefficients, np.array(command), np.array(current)
        for _ in range(1000):
            x = rk4_step(np.array(x), held, 0.01, water, 1, c, flat).tolist()
        return x

    def kernel_steps(x):  # the compiled step alone: the state an array in and out
        c, held, water, state = compiled.coefficients, np.array(command), np.array(current), np.array(x)
        for _ in range(1000):
            state = rk4_step(state, held, 0.01, water, 1, c, flat)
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
            "model_rtf_at_10ms": round(rates["compiled"] * 0.01, 1), **_model_in_waves(seconds),
            **_model_first_call()}


def _model_in_waves(seconds: float) -> dict:
    """Simulator.step in sea state 4 (60 components on 16 strips, every step) against a flat sea, one run."""
    from infante_sim.params import load_parameters
    from infante_sim.simulator import Simulator
    from infante_sim.waves import WaveField, sea_state

    params = load_parameters()
    rates = {}
    for name, sea in (("flat", None), ("waves", WaveField.realise(sea_state("ss4")))):
        sim = Simulator(params, dt=0.01, initial_depth=10.0, waves=sea)
        sim.step()  # the first call's compile or cache load left out
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            for _ in range(500):
                sim.step()
            steps += 500
        rates[name] = steps / (time.perf_counter() - start)
    return {"model_steps_per_s_in_waves": round(rates["waves"], 1),
            "model_waves_over_flat": round(rates["waves"] / rates["flat"], 2)}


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


def bench_sim_node(sim_seconds: float = 60.0, executor_name: str = "single") -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from infante_control.nodes.open_loop_node import OpenLoopNode
    from infante_sim.sim_node import SimNode

    context = Context()
    rclpy.init(context=context, domain_id=domain())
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


def bench_model_section() -> dict:
    """The plant's steps and first call, and the simulator node with both executors."""
    return {**bench_model(), **bench_sim_node(), **bench_sim_node(executor_name="events")}
