"""The gain-scheduled autopilot's step and the bank's design time."""

from __future__ import annotations

import time

from benchmarks.common import pulse_run


def bench_gs() -> dict:
    import warnings

    import numpy as np

    from infante_control.design.bank_design import design_bank
    from infante_control.scheduled.autopilot import GsAutopilot
    from infante_sim.params import load_parameters

    warnings.filterwarnings("ignore", message="Solution may be inaccurate")
    params = load_parameters()
    out = pulse_run(GsAutopilot(params))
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
