"""The navigation filter's step."""

from __future__ import annotations

import time


def bench_nav(seconds: float = 2.0) -> dict:
    """The navigation filter: an IMU prediction and the heading's correction (what every 10 ms costs).

    Compiled (as flown) and the same functions interpreted (``py_func``: numba's original Python),
    in one run: ekf_speedup_vs_interpreted is what compiling the one copy buys.
    """
    import numpy as np
    from infante_nav import compiled_ekf
    from infante_nav.ekf import FilterNoise, NavigationFilter

    from infante_sim.sensors import load_sensor_parameters

    noise = FilterNoise.from_sensor_parameters(load_sensor_parameters())
    rate, force = np.array([0.001, -0.002, 0.01]), np.array([0.05, 0.0, -9.81])
    kernels = ("predict", "transition", "add_process_noise", "innovation_test", "fuse", "_wrap")
    compiled = {name: getattr(compiled_ekf, name) for name in kernels}
    rates = {}
    for kind in ("interpreted", "compiled"):
        for name, kernel in compiled.items():
            setattr(compiled_ekf, name, kernel if kind == "compiled" else kernel.py_func)
        try:
            f = NavigationFilter(noise, (0.0, 0.0, 20.0), (2.0, 0.0, 0.0), 0.3)
            f.predict(0.01, rate, force, 0.0, 0.01)  # the first calls load (or compile) the kernels
            f.correct_heading(0.3)
            steps, start = 1, time.perf_counter()
            while time.perf_counter() - start < seconds:
                for _ in range(100):
                    steps += 1
                    f.predict(steps * 0.01, rate, force, 0.0, 0.01)
                    f.correct_heading(0.3)
            rates[kind] = (steps - 1) / (time.perf_counter() - start)
        finally:
            for name, kernel in compiled.items():
                setattr(compiled_ekf, name, kernel)
    return {"ekf_steps_per_s_interpreted": round(rates["interpreted"], 1),
            "ekf_steps_per_s": round(rates["compiled"], 1),
            "ekf_speedup_vs_interpreted": round(rates["compiled"] / rates["interpreted"], 1)}
