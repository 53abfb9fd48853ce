"""Monte Carlo robustness of both controllers on the pure core (no rclpy).

Each sample perturbs the *plant* (the controllers keep the nominal model): every
hydrodynamic coefficient by an independent uniform factor in [1 - h, 1 + h] (h = 0.2),
mass and buoyancy each by [1 - b, 1 + b] (b = 0.02; mass scales the inertias too), a
horizontal current of random direction and speed up to 0.3 m/s, and sensor noise. The case
is an 8 m depth change at 2 m/s (t = 5 s), run for 60 s.

A run *meets the depth goals* when the depth overshoot is at most 5 %, the steady-state
error under 0.1 m, |pitch| at most 0.35 rad, and the state stays finite.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
from infante_missions.closed_loop import run
from infante_sim.params import InfanteParameters
from infante_sim.simulator import CurrentConfig, NoiseConfig, SimulationDiverged, Simulator

HYDRODYNAMIC = tuple(f.name for f in dataclasses.fields(InfanteParameters)
                     if f.name[:2] in ("X_", "Y_", "Z_", "K_", "M_", "N_"))
GOALS = {"depth_overshoot_pct": 5.0, "steady_state_error_m": 0.1, "pitch_max_abs_rad": 0.35}
NOISE = NoiseConfig(depth_m=0.02, attitude_rad=0.001, rate_rad_s=0.001, velocity_mps=0.01)


@dataclasses.dataclass(frozen=True)
class Sample:
    """One dispersed run: coefficient multipliers, mass factor, current [m/s], seed."""

    index: int
    factors: dict  # coefficient -> multiplier
    mass_factor: float
    buoyancy_factor: float
    current_ned: tuple[float, float, float]
    seed: int


def draw_samples(n: int, seed: int, hydro: float = 0.2, mass: float = 0.02, current: float = 0.3) -> list[Sample]:
    """``n`` reproducible dispersions: hydrodynamics +/-``hydro``, mass +/-``mass``, current <= ``current`` m/s."""
    rng = np.random.default_rng(seed)
    samples = []
    for i in range(n):
        factors = {name: float(rng.uniform(1 - hydro, 1 + hydro)) for name in HYDRODYNAMIC}
        speed, heading = float(rng.uniform(0, current)), float(rng.uniform(-math.pi, math.pi))
        samples.append(Sample(i, factors, float(rng.uniform(1 - mass, 1 + mass)),
                              float(rng.uniform(1 - mass, 1 + mass)),
                              (speed * math.cos(heading), speed * math.sin(heading), 0.0), int(rng.integers(2**31))))
    return samples


def perturbed(params: InfanteParameters, sample: Sample) -> InfanteParameters:
    """The plant parameters of one dispersed run."""
    changes = {name: getattr(params, name) * f for name, f in sample.factors.items()}
    changes.update(mass=params.mass * sample.mass_factor, inertia_x=params.inertia_x * sample.mass_factor,
                   inertia_y=params.inertia_y * sample.mass_factor, inertia_z=params.inertia_z * sample.mass_factor,
                   buoyancy_ratio=params.buoyancy_ratio * sample.buoyancy_factor / sample.mass_factor)
    return params.replace(**changes)


def wilson_interval(successes: int, runs: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a success fraction (95 % by default); well behaved at 0 and 100 %.

    Wilson, J. Am. Stat. Assoc. 22 (1927). A plain normal interval p +/- z sqrt(p (1 - p) / n)
    collapses to a point when every run succeeds; Wilson's does not.

    >>> [round(v, 4) for v in wilson_interval(200, 200)]
    [0.9812, 1.0]
    >>> [round(v, 4) for v in wilson_interval(188, 200)]
    [0.8981, 0.9653]
    """
    if runs < 1 or not 0 <= successes <= runs:
        raise ValueError(f"need 0 <= successes <= runs and runs >= 1, got {successes} of {runs}")
    p = successes / runs
    denom = 1.0 + z * z / runs
    centre = (p + z * z / (2 * runs)) / denom
    half = z * math.sqrt(p * (1 - p) / runs + z * z / (4 * runs * runs)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def meets_goals(metrics: dict) -> bool:
    """True when a run did not diverge and every goal of :data:`GOALS` holds."""
    return (not metrics.get("diverged") and all(
        math.isfinite(metrics.get(k, math.nan)) and metrics[k] <= limit for k, limit in GOALS.items()))


def run_sample(params: InfanteParameters, sample: Sample, controller: str, duration_s: float = 60.0) -> dict:
    """One closed-loop run; returns the metrics plus ``success`` and the sample's headline numbers."""
    from infante_control.mpc.autopilot import MpcAutopilot, load_preset
    from infante_control.scheduled.autopilot import GsAutopilot

    plant = perturbed(params, sample)
    autopilot = MpcAutopilot(params, load_preset("tuned")) if controller == "mpc" else GsAutopilot(params)
    guidance = Guidance(DepthProfile("step", depth_m=10.0, final_m=18.0, start_s=5.0), SpeedProfile(2.0), None, 0.0)
    try:
        sim = Simulator(plant, dt=0.01, initial_depth=10.0, current=CurrentConfig(sample.current_ned), noise=NOISE,
                        seed=sample.seed)
        metrics = dict(run(sim, autopilot, guidance, duration_s)["metrics"])
    except (SimulationDiverged, ValueError) as exc:
        metrics = {"diverged": str(exc)}
    metrics["success"] = meets_goals(metrics)
    metrics["index"] = sample.index
    metrics["controller"] = controller
    metrics["buoyancy_factor"] = sample.buoyancy_factor
    metrics["mass_factor"] = sample.mass_factor
    metrics["current_mps"] = math.hypot(*sample.current_ned[:2])
    return metrics
