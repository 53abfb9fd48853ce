"""The stacks against their ceilings, each run in a fresh process, rounds interleaved."""

from __future__ import annotations

import time
from pathlib import Path

from benchmarks.common import child, domain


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
    from benchmarks.ceiling import ceiling

    return ceiling(duration, domain_id, raw)


#: Rounds of (typed ceiling, MPC stack, raw ceiling, GS stack) in bench_stack, and each run's sim time [s].
STACK_ROUNDS, STACK_SECONDS = 3, 300.0


def bench_stack(rounds: int = STACK_ROUNDS, seconds: float = STACK_SECONDS) -> dict:
    """The stacks' RTF and their efficiency against the ceilings: medians over interleaved rounds.

    This machine's speed drifts by tens of percent within a minute (a shared VM); each round runs
    the four back to back, so a ratio is taken within a round, and the median of the rounds'
    ratios is what is printed (every round's ratio is in the JSON too).
    """
    import statistics

    domain_id = domain()
    runs: dict[str, list[dict]] = {"ceiling": [], "mpc": [], "raw": [], "gs": []}
    for _ in range(rounds):
        runs["ceiling"].append(child("stack", f"_ceiling_one({seconds}, {domain_id})"))
        runs["mpc"].append(child("stack", f"_stack_one('mpc', 'events', {seconds}, {domain_id})"))
        runs["raw"].append(child("stack", f"_ceiling_one({seconds}, {domain_id}, raw=True)"))
        runs["gs"].append(child("stack", f"_stack_one('gs', 'events', {seconds}, {domain_id})"))
    single = child("stack", f"_stack_one('mpc', 'single', 120.0, {domain_id})")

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
