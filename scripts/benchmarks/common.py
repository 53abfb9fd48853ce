"""What the benchmark sections share: one DDS domain per run, child processes, the pulse case."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCRIPTS = Path(__file__).resolve().parent.parent

_DOMAIN: list[int] = []


def domain() -> int:
    """A DDS domain no other run is on (picked once per bench run)."""
    if not _DOMAIN:
        from infante_ros.discovery import pick_domain

        _DOMAIN.append(pick_domain())
    return _DOMAIN[0]



def child(module: str, call: str) -> dict:
    """``call`` (an expression on ``benchmarks.<module>``) in a fresh process; its dict result.

    A figure must not depend on what ran before it in the process (its threads, its heap).
    """
    code = (f"import sys, json; sys.path.insert(0, {str(SCRIPTS)!r}); import benchmarks.{module} as m; "
            f"print(json.dumps(m.{call}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=1800)
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-3000:])
    return json.loads(done.stdout.strip().splitlines()[-1])


def pulse_run(autopilot, duration: float = 110.0):
    from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
    from infante_missions.closed_loop import run
    from infante_sim.params import load_parameters
    from infante_sim.simulator import Simulator

    sim = Simulator(load_parameters(), dt=0.01, initial_depth=10.0)
    guidance = Guidance(DepthProfile("pulse", depth_m=10.0, amplitude_m=8.0, start_s=10.0, period_s=100.0),
                        SpeedProfile(2.0), None, 0.0)
    return run(sim, autopilot, guidance, duration)


def with_qp_form(preset, form: str):
    import dataclasses

    return dataclasses.replace(preset, vertical=dataclasses.replace(preset.vertical, qp_form=form),
                               heading=dataclasses.replace(preset.heading, qp_form=form))


def with_solver(preset, solver: str):
    import dataclasses

    return dataclasses.replace(preset, vertical=dataclasses.replace(preset.vertical, qp_solver=solver),
                               heading=dataclasses.replace(preset.heading, qp_solver=solver))
