"""Design of the gain-scheduled depth and heading controllers (pure, no rclpy).

Each loop is a plant linearized at a forward speed plus fixed controller dynamics: an
integrator on the tracked output's error and a first-order shaping filter of bandwidth
``filter_rad_s`` on each actuator (they limit the actuation bandwidth, as the seed says).
The design variable is a static gain K on the augmented plant (see :mod:`.hinf`):

    v = K [y_meas; x_int; x_filter],   x_filter' = -wf x_filter + wf v,   fins = x_filter

so the controller is of order (number of integrators + number of fins), against the
full-order design's order (plant + integrators + filters).

Vertical loop: plant [w, q, z, theta], fins [bow, stern], measured [z, theta, q] (heave
velocity is not measured on INFANTE), integrator on depth. Heading loop: plant [v, r, psi],
rudder, measured [psi, r], integrator on heading.

Generalized plant: exogenous w = [disturbance accelerations (weighted); measurement noise
(weighted)], performance z = [W_int x_int; W_y (tracked outputs); W_u fins; W_v v].
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from infante_control.common.autopilot import PlantFamily
from infante_control.design import hinf
from infante_control.scheduled.bank import BANK_FILE, BANK_FORMAT_VERSION, bank_hash, interpolate_gain
from infante_sim.params import InfanteParameters

DEFAULT_SPEEDS = (1.0, 1.5, 2.0, 2.5)


@dataclasses.dataclass(frozen=True)
class LoopSpec:
    """One loop's structure and weights (units: the plant's; weights are per unit)."""

    name: str
    plant_states: tuple[str, ...]
    inputs: tuple[str, ...]
    measured: tuple[int, ...]  # plant-state indices of the measured outputs
    integrated: tuple[int, ...]  # plant-state indices whose errors are integrated
    tracked: tuple[int, ...]  # plant-state indices penalized in z
    disturbed: tuple[int, ...]  # plant-state indices where disturbance accelerations enter
    filter_rad_s: float
    w_int: tuple[float, ...]
    w_tracked: tuple[float, ...]
    w_fin: float
    w_v: float
    w_disturbance: float
    w_noise: tuple[float, ...]


VERTICAL = LoopSpec(name="vertical", plant_states=("w", "q", "z", "theta"), inputs=("delta_b", "delta_s"),
                    measured=(2, 3, 1), integrated=(2,), tracked=(2, 3), disturbed=(0, 1), filter_rad_s=2.0,
                    w_int=(0.03,), w_tracked=(0.2, 2.0), w_fin=1.0, w_v=0.2, w_disturbance=0.05,
                    w_noise=(0.02, 0.002, 0.002))
HEADING = LoopSpec(name="heading", plant_states=("v", "r", "psi"), inputs=("delta_r",), measured=(2, 1),
                   integrated=(2,), tracked=(2,), disturbed=(1,), filter_rad_s=2.0, w_int=(0.05,), w_tracked=(1.0,),
                   w_fin=1.0, w_v=0.2, w_disturbance=0.05, w_noise=(0.002, 0.002))


def generalized_plant(spec: LoopSpec, A: np.ndarray, B: np.ndarray) -> hinf.GeneralizedPlant:
    """The augmented plant [plant; integrator; filters] with SOF measurement [y_meas; x_int; x_filter]."""
    n, m = B.shape
    nm, nd, ni = len(spec.measured), len(spec.disturbed), len(spec.integrated)
    wf = spec.filter_rad_s
    na = n + ni + m
    Aa = np.zeros((na, na))
    Aa[:n, :n] = A
    Aa[:n, n + ni:] = B
    for i, state in enumerate(spec.integrated):
        Aa[n + i, state] = 1.0
    Aa[n + ni:, n + ni:] = -wf * np.eye(m)
    B2 = np.zeros((na, m))
    B2[n + ni:, :] = wf * np.eye(m)
    B1 = np.zeros((na, nd + nm))
    for j, state in enumerate(spec.disturbed):
        B1[state, j] = spec.w_disturbance
    C_meas = np.zeros((nm, n))
    for i, state in enumerate(spec.measured):
        C_meas[i, state] = 1.0
    C2 = np.vstack([np.hstack([C_meas, np.zeros((nm, ni + m))]), np.hstack([np.zeros((ni + m, n)), np.eye(ni + m)])])
    D21 = np.zeros((nm + ni + m, nd + nm))
    D21[:nm, nd:] = np.diag(spec.w_noise)
    rows = [np.hstack([np.zeros((ni, n)), np.diag(spec.w_int), np.zeros((ni, m))])]
    for state, weight in zip(spec.tracked, spec.w_tracked):
        row = np.zeros((1, na))
        row[0, state] = weight
        rows.append(row)
    rows.append(np.hstack([np.zeros((m, n + ni)), spec.w_fin * np.eye(m)]))
    rows.append(np.zeros((m, na)))
    C1 = np.vstack(rows)
    D12 = np.zeros((C1.shape[0], m))
    D12[-m:, :] = spec.w_v * np.eye(m)
    D11 = np.zeros((C1.shape[0], nd + nm))
    return hinf.GeneralizedPlant(A=Aa, B1=B1, B2=B2, C1=C1, D11=D11, D12=D12, C2=C2, D21=D21)


def loop_model(family: PlantFamily, spec: LoopSpec, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """The plant (A, B) of one loop at ``speed`` [m/s]."""
    return family.vertical(speed) if spec.name == "vertical" else family.horizontal(speed)


def certify(gp: hinf.GeneralizedPlant, K: np.ndarray) -> dict:
    """Independent checks of one closed loop: stability, and the H-infinity norm two ways."""
    A, B, C, D = gp.closed_loop(K)
    eig = np.linalg.eigvals(A)
    return {"stable": bool(np.max(eig.real) < 0), "max_real_eig": float(np.max(eig.real)),
            "hinf_hamiltonian": hinf.hinf_norm_hamiltonian(A, B, C, D),
            "hinf_sweep": hinf.hinf_norm_sweep(A, B, C, D, points=400)}


def design_loop(params: InfanteParameters, spec: LoopSpec, speeds=DEFAULT_SPEEDS, log=print) -> dict:
    """Point designs at ``speeds``, from the seed's 2 m/s point outwards (each warm-starts its neighbour)."""
    family = PlantFamily(params)
    speeds = sorted(float(s) for s in speeds)
    anchor = min(range(len(speeds)), key=lambda i: abs(speeds[i] - 2.0))
    order = [anchor] + [i for pair in zip(range(anchor + 1, len(speeds)), range(anchor - 1, -1, -1)) for i in pair]
    order += [i for i in range(len(speeds)) if i not in order]
    designs: dict[int, dict] = {}
    for i in order:
        speed = speeds[i]
        start = time.perf_counter()
        gp = generalized_plant(spec, *loop_model(family, spec, speed))
        neighbours = [designs[j] for j in (i - 1, i + 1) if j in designs]
        warm = np.array(neighbours[0]["K"]) if neighbours else None
        result = hinf.sof_hinf(gp, warm_start=warm)
        cert = certify(gp, result.K)
        designs[i] = {"speed": speed, "K": result.K.tolist(), "gamma_lmi": result.gamma_lmi,
                      "gamma_full_order": result.gamma_full_order, "gamma_hamiltonian": cert["hinf_hamiltonian"],
                      "gamma_sweep": cert["hinf_sweep"], "stable": cert["stable"],
                      "max_real_eig": cert["max_real_eig"], "ccl_iterations": result.ccl_iterations,
                      "vk_iterations": result.vk_iterations, "warm_started": result.warm_started,
                      "seconds": time.perf_counter() - start}
        log(f"  {spec.name:8s} u = {speed:4.2f} m/s: gamma {result.gamma_lmi:.4f} (Hamiltonian "
            f"{cert['hinf_hamiltonian']:.4f}, full order {result.gamma_full_order:.4f}), "
            f"{'warm' if result.warm_started else 'CCL'} in {designs[i]['seconds']:.2f} s")
    return {"spec": dataclasses.asdict(spec), "points": [designs[i] for i in range(len(speeds))]}


def check_fine_grid(params: InfanteParameters, spec: LoopSpec, points: list[dict], step: float = 0.05) -> dict:
    """Frozen-speed closed loops of the interpolated controller against the plant linearized there."""
    family = PlantFamily(params)
    lo, hi = points[0]["speed"], points[-1]["speed"]
    speeds = np.round(np.arange(lo, hi + 1e-9, step), 6)
    rows = []
    for speed in speeds:
        gp = generalized_plant(spec, *loop_model(family, spec, float(speed)))
        K = interpolate_gain(points, float(speed))
        A, B, C, D = gp.closed_loop(K)
        stable = hinf.is_stable(A)
        rows.append({"speed": float(speed), "stable": stable,
                     "gamma": hinf.hinf_norm_hamiltonian(A, B, C, D) if stable else math.inf})
    return {"step": step, "all_stable": all(r["stable"] for r in rows),
            "worst_gamma": max(r["gamma"] for r in rows), "points": rows}


def _versions() -> dict:
    import clarabel
    import cvxpy
    import scipy

    return {"cvxpy": cvxpy.__version__, "clarabel": clarabel.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__}


def design_bank(params: InfanteParameters, speeds=DEFAULT_SPEEDS, log=print, check_step: float = 0.05) -> dict:
    """Both loops at ``speeds``, certified and checked on a fine grid; the bank document."""
    start = time.perf_counter()
    bank = {"format_version": BANK_FORMAT_VERSION, "plant_hash": params.hash(), "speeds": sorted(speeds),
            "solver": hinf.SOLVER, "algorithm": "Gahinet-Apkarian projected LMIs; SOF by cone complementarity "
            "linearization (El Ghaoui, Oustry, Ait Rami 1997) with bisection on gamma; V-K polishing",
            "versions": _versions(), "loops": {}}
    for spec in (VERTICAL, HEADING):
        loop = design_loop(params, spec, speeds, log)
        loop["fine_grid"] = check_fine_grid(params, spec, loop["points"], check_step)
        log(f"  {spec.name:8s} fine grid every {check_step} m/s: all stable {loop['fine_grid']['all_stable']}, "
            f"worst gamma {loop['fine_grid']['worst_gamma']:.4f}")
        bank["loops"][spec.name] = loop
    bank["design_seconds"] = time.perf_counter() - start
    bank["content_hash"] = bank_hash(bank)
    return bank


def save_bank(bank: dict, path: Path | None = None) -> Path:
    """Write the bank document as JSON (default: the package's ``config/gs_bank.json``)."""
    path = Path(path) if path else BANK_FILE
    path.write_text(json.dumps(bank, indent=1, default=float) + "\n", encoding="utf-8")
    return path


