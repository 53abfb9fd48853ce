"""Design of the gain-scheduled depth and heading controllers (pure, no rclpy).

Each loop is a plant linearized at a forward speed, the fins' first-order servo lag, and fixed
controller dynamics: an integrator on each tracked output's error and a first-order shaping
filter of bandwidth ``filter_rad_s`` on each actuator (they limit the actuation bandwidth, as
the seed says). The design variable is a static gain K on the augmented plant (see
:mod:`.hinf`):

    v = K [y_meas; x_int; x_filter],   x_filter' = -wf x_filter + wf v,   fin command = x_filter

so the controller is of order (number of integrators + number of fins), against the
full-order design's order (plant + lag + integrators + filters).

Vertical loop: plant [w, q, z, theta], fins [bow, stern], measured [z, theta, q] (heave
velocity is not measured on INFANTE), integrators on the depth error *and* the pitch error.
Two fins need two integrators: with one (on depth), one combination of the two integrated fin
commands is unobserved by the integral action, so the velocity form's closed loop has an
eigenvalue at exactly 1 (a neutral mode) and keeps whatever pitch and fin crossing an upset or
a saturation leaves. With the pitch integrator the fin split is fixed by the design (pitch on
its reference, depth on its reference), and every closed-loop eigenvalue is inside the unit
circle. Heading loop: plant [v, r, psi], rudder, measured [psi, r], integrator on heading.

Generalized plant: exogenous w = [disturbance accelerations; measurement noise; uncertainty
inputs], performance z = [W_int x_int; W_y (tracked outputs); W_u fins; W_v v; uncertainty
outputs].

Weights, and why (the seed gives the structure, integrators plus shaping filters, but no
numbers; ours are stated at the reference speed U0 = 2 m/s and scaled with s = U / U0):

* closed-loop bandwidth grows with speed: the shaping filter's bandwidth and the integral
  weight (relative to the tracking weight) scale with s, so the integral action's corner
  frequency w_int / w_y grows with U as the fins' authority does;
* fin effort is weighted in force units: the fins' lift is proportional to U^2, so w_fin and
  w_v scale with s^2, and so do the tracking weights (the balance between them, hence the
  bandwidth, does not collapse at low speed where a radian of fin buys a quarter of the force);
* uncertainty: +/-20 % in the hydrodynamic coefficients, as the Monte Carlo disperses them,
  enters as an unstructured perturbation of the damping rows and of the fin effectiveness:
  z_unc = 0.2 [A_hh x_h; B_h delta], fed back into the same rows through w_unc (x_h the
  hydrodynamic states, w, q or v, r), scaled at the input by ``w_uncertainty_input`` (the
  disturbance weight: with a unit input the perturbation channel would outweigh every
  performance channel, gamma 2.85 and gains 3x larger, for no robustness gained). Its weight
  in the H-infinity objective keeps the design away from gains that only work on the nominal
  coefficients; the certificate of robustness
  is not this bound (it is conservative and mixed with performance) but the disk margins and
  the Monte Carlo (``scripts/review_design.py``, ``scripts/robustness.py``).

Every design point is solved on its own (CCL from scratch, then V-K), not warm-started from a
neighbour: a warm start that is kept unless gamma improves by 0.1 % made the bank one fixed
controller.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
from infante_core.errors import InputError

from infante_control.common.autopilot import PlantFamily
from infante_control.design import hinf
from infante_control.scheduled.bank import BANK_FILE, BANK_FORMAT_VERSION, bank_hash, interpolate_gain
from infante_sim.params import InfanteParameters

DEFAULT_SPEEDS = (1.0, 1.5, 2.0, 2.5)
REFERENCE_SPEED_MPS = 2.0


@dataclasses.dataclass(frozen=True)
class Weights:
    """The weights of one loop at one speed (units: the plant's; each per unit of its signal).

    ``filter_rad_s`` is the shaping filter's bandwidth [rad/s]; ``w_int`` weigh the integrators,
    ``w_tracked`` the tracked outputs, ``w_fin`` the fin commands, ``w_v`` their filter input,
    ``w_disturbance`` the disturbance accelerations, ``w_noise`` the measurement noise, and
    ``w_uncertainty`` / ``w_uncertainty_input`` the perturbation channel (see the module docstring).
    """

    filter_rad_s: float
    w_int: tuple[float, ...]
    w_tracked: tuple[float, ...]
    w_fin: float
    w_v: float
    w_disturbance: float
    w_noise: tuple[float, ...]
    w_uncertainty: float = 0.2
    w_uncertainty_input: float = 0.05

    def at(self, speed: float) -> Weights:
        """These weights (stated at :data:`REFERENCE_SPEED_MPS`) at ``speed`` [m/s].

        Bandwidths scale with s = U / U0, effort and tracking with s^2, the integrators with s^3
        (so the integral corner w_int / w_y grows as s).

        >>> w = VERTICAL.weights.at(1.0)
        >>> round(w.filter_rad_s / VERTICAL.weights.filter_rad_s, 3), round(w.w_fin / VERTICAL.weights.w_fin, 3)
        (0.5, 0.25)
        """
        s = speed / REFERENCE_SPEED_MPS
        return dataclasses.replace(self, filter_rad_s=self.filter_rad_s * s,
                                   w_int=tuple(w * s ** 3 for w in self.w_int),
                                   w_tracked=tuple(w * s ** 2 for w in self.w_tracked), w_fin=self.w_fin * s ** 2,
                                   w_v=self.w_v * s ** 2)


@dataclasses.dataclass(frozen=True)
class LoopSpec:
    """One loop's structure, and its weights at :data:`REFERENCE_SPEED_MPS` (``weights.at(U)`` at U).

    ``uncertain`` are the plant-state indices whose rows carry hydrodynamic forces (the
    +/- ``w_uncertainty`` perturbation); ``fin_lag_s`` the fins' servo time constant [s];
    ``speeds`` the loop's design speeds [m/s] (the bank's when ``design_bank`` is given none).

    ``design_lag_s`` [s] is the lag the design plant carries instead (None: ``fin_lag_s``): the
    servo's plus half the 0.1 s sample time, the delay of the zero-order hold that the
    continuous design does not see and the sampled loop flies with. ``decay_rate_rad_s``
    [1/s] places every closed-loop pole left of -decay_rate: the H-infinity problem is solved
    for the shifted plant A + decay_rate I, whose stable closed loop is the original's shifted
    right (Chilali & Gahinet's alpha-stability region; the slowest mode's time constant is then
    at most 1 / decay_rate at every design point).
    """

    name: str
    plant_states: tuple[str, ...]
    inputs: tuple[str, ...]
    measured: tuple[int, ...]  # plant-state indices of the measured outputs
    integrated: tuple[int, ...]  # plant-state indices whose errors are integrated
    tracked: tuple[int, ...]  # plant-state indices penalized in z
    disturbed: tuple[int, ...]  # plant-state indices where disturbance accelerations enter
    uncertain: tuple[int, ...]  # plant-state indices whose rows are hydrodynamic (uncertain)
    weights: Weights
    fin_lag_s: float = 0.1
    design_lag_s: float | None = None
    decay_rate_rad_s: float = 0.0
    speeds: tuple[float, ...] = DEFAULT_SPEEDS


#: The depth loop's design speeds [m/s]: every 0.25 m/s. Points designed on their own are
#: interpolated; with the decay-rate constraint, four points (every 0.5 m/s) left a 7.3 s mode and
#: a 0.27 sampled margin between them (at 1.1-1.2 m/s).
VERTICAL_SPEEDS = (1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5)
#: The depth loop as the seed measures it (depth, pitch, pitch rate; heave velocity not measured):
#: the first bank's weights (integrators 0.03, tracking 0.5 / 2.0) left its slowest mode, an
#: integrator's, at 15-28 s (H-infinity minimizes the worst channel's peak and leaves a slow
#: integrator alone); every pole placed left of -0.2 1/s (at most 5 s), with the margin this costs
#: bought back by designing against a 0.25 s lag (the servo's 0.1 s, the hold's half sample and the
#: backward difference's) and a fin-rate weight of 1.0 (0.2): sampled simultaneous input disk margin
#: 0.75 -> 0.55, slowest mode 27.6 -> 4.46 s, a 0.25 rad pitch flown out in 14.1 s. Measured
#: neighbours (decay, design lag, w_v -> slowest mode, sampled margin): 0.2, 0.1, 0.2 -> 4.66 s, 0.37;
#: 0.2, 0.2, 0.5 -> 4.63 s, 0.50; 0.3, 0.25, 1.0 -> 3.02 s, 0.48 (the pitch in 10.5 s). Kept beside
#: the bank (config/gs_bank_three_measurements.json) for comparison.
VERTICAL_THREE_MEASUREMENTS = LoopSpec(
    name="vertical", plant_states=("w", "q", "z", "theta"), inputs=("delta_b", "delta_s"), measured=(2, 3, 1),
    integrated=(2, 3), tracked=(2, 3), disturbed=(0, 1), uncertain=(0, 1),
    weights=Weights(filter_rad_s=2.0, w_int=(0.03, 0.03), w_tracked=(0.5, 2.0), w_fin=1.0, w_v=1.0,
                    w_disturbance=0.05, w_noise=(0.02, 0.002, 0.002)),
    design_lag_s=0.25, decay_rate_rad_s=0.2, speeds=VERTICAL_SPEEDS)
#: The depth loop flown: the same weights with the heave velocity measured as well (the DVL's, or the
#: estimate's: body w, 0 at trim; its noise weight 0.01 m/s) and every pole left of -0.3 1/s. With
#: three measurements no design of the 20 tried traded the pitch against the margin (10.4 s at best);
#: the fourth buys both: sampled input margin 0.545 -> 0.89, slowest mode 4.46 -> 2.45 s, the pitch
#: in 14.1 -> 9.3 s; the output margin 0.465 -> 0.44.
VERTICAL = dataclasses.replace(
    VERTICAL_THREE_MEASUREMENTS, measured=(2, 3, 1, 0), decay_rate_rad_s=0.3,
    weights=dataclasses.replace(VERTICAL_THREE_MEASUREMENTS.weights, w_noise=(0.02, 0.002, 0.002, 0.01)))
HEADING = LoopSpec(name="heading", plant_states=("v", "r", "psi"), inputs=("delta_r",), measured=(2, 1),
                   integrated=(2,), tracked=(2,), disturbed=(1,), uncertain=(0, 1),
                   weights=Weights(filter_rad_s=2.0, w_int=(2.0,), w_tracked=(1.0,), w_fin=1.0, w_v=0.2,
                                   w_disturbance=0.05, w_noise=(0.002, 0.002)))


def generalized_plant(spec: LoopSpec, A: np.ndarray, B: np.ndarray, speed: float) -> hinf.GeneralizedPlant:
    """The augmented plant [plant; fin lag; integrators; filters] at ``speed`` [m/s].

    SOF measurement [y_meas; x_int; x_filter]; the filter states are the fin commands, the lag
    states the fin positions (first-order servo of ``spec.fin_lag_s``).
    """
    wt = spec.weights.at(speed)
    n, m = B.shape
    nm, nd, ni, nu = len(spec.measured), len(spec.disturbed), len(spec.integrated), len(spec.uncertain)
    lag, wf = spec.fin_lag_s, wt.filter_rad_s
    ip, il, ii, iff = 0, n, n + m, n + m + ni  # offsets of the plant, lag, integrator, filter states
    na = n + m + ni + m
    Aa = np.zeros((na, na))
    Aa[ip:il, ip:il] = A
    Aa[ip:il, il:ii] = B
    Aa[il:ii, il:ii] = -np.eye(m) / lag
    Aa[il:ii, iff:] = np.eye(m) / lag
    for i, state in enumerate(spec.integrated):
        Aa[ii + i, state] = 1.0
    Aa[iff:, iff:] = -wf * np.eye(m)
    B2 = np.zeros((na, m))
    B2[iff:, :] = wf * np.eye(m)
    # exogenous inputs: disturbances, noise, then the uncertainty channels (damping, fin effectiveness)
    n_unc = 2 * nu if wt.w_uncertainty > 0 else 0
    B1 = np.zeros((na, nd + nm + n_unc))
    for j, state in enumerate(spec.disturbed):
        B1[state, j] = wt.w_disturbance
    for j, state in enumerate(spec.uncertain if n_unc else ()):
        B1[state, nd + nm + j] = wt.w_uncertainty_input
        B1[state, nd + nm + nu + j] = wt.w_uncertainty_input
    C_meas = np.zeros((nm, n))
    for i, state in enumerate(spec.measured):
        C_meas[i, state] = 1.0
    C2 = np.vstack([np.hstack([C_meas, np.zeros((nm, m + ni + m))]),
                    np.hstack([np.zeros((ni + m, n + m)), np.eye(ni + m)])])
    D21 = np.zeros((nm + ni + m, B1.shape[1]))
    D21[:nm, nd:nd + nm] = np.diag(wt.w_noise)
    rows = [np.hstack([np.zeros((ni, n + m)), np.diag(wt.w_int), np.zeros((ni, m))])]
    for state, weight in zip(spec.tracked, wt.w_tracked):
        row = np.zeros((1, na))
        row[0, state] = weight
        rows.append(row)
    rows.append(np.hstack([np.zeros((m, n + m + ni)), wt.w_fin * np.eye(m)]))
    rows.append(np.zeros((m, na)))
    if n_unc:
        hyd = list(spec.uncertain)
        damping = np.zeros((nu, na))
        damping[:, hyd] = wt.w_uncertainty * A[np.ix_(hyd, hyd)]
        effectiveness = np.zeros((nu, na))
        effectiveness[:, il:ii] = wt.w_uncertainty * B[hyd, :]
        rows += [damping, effectiveness]
    C1 = np.vstack(rows)
    D12 = np.zeros((C1.shape[0], m))
    v_row = C1.shape[0] - m - n_unc
    D12[v_row:v_row + m, :] = wt.w_v * np.eye(m)
    D11 = np.zeros((C1.shape[0], B1.shape[1]))
    return hinf.GeneralizedPlant(A=Aa, B1=B1, B2=B2, C1=C1, D11=D11, D12=D12, C2=C2, D21=D21)


def design_plant(spec: LoopSpec, A: np.ndarray, B: np.ndarray, speed: float) -> hinf.GeneralizedPlant:
    """The generalized plant the synthesis solves: the design lag, and shifted by the decay rate."""
    lag = spec.fin_lag_s if spec.design_lag_s is None else spec.design_lag_s
    gp = generalized_plant(dataclasses.replace(spec, fin_lag_s=lag), A, B, speed)
    if spec.decay_rate_rad_s:
        gp = dataclasses.replace(gp, A=gp.A + spec.decay_rate_rad_s * np.eye(gp.n))
    return gp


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


def design_point(params: InfanteParameters, spec: LoopSpec, speed: float, family: PlantFamily | None = None) -> dict:
    """One point design at ``speed`` [m/s], solved on its own and certified independently."""
    family = family or PlantFamily(params)
    start = time.perf_counter()
    A, B = loop_model(family, spec, speed)
    gp = design_plant(spec, A, B, speed)
    result = hinf.sof_hinf(gp)
    cert = certify(gp, result.K)
    # the same gain on the plant as it is (the servo's lag, no shift): its stability and its gamma
    actual = certify(generalized_plant(spec, A, B, speed), result.K)
    wt = spec.weights.at(speed)
    return {"speed": speed, "K": result.K.tolist(), "filter_rad_s": wt.filter_rad_s,
            "weights": dataclasses.asdict(wt), "gamma_lmi": result.gamma_lmi,
            "gamma_full_order": result.gamma_full_order, "gamma_hamiltonian": cert["hinf_hamiltonian"],
            "gamma_sweep": cert["hinf_sweep"], "stable": cert["stable"], "max_real_eig": cert["max_real_eig"],
            "gamma_unshifted": actual["hinf_hamiltonian"], "stable_unshifted": actual["stable"],
            "max_real_eig_unshifted": actual["max_real_eig"],
            "ccl_iterations": result.ccl_iterations, "vk_iterations": result.vk_iterations,
            "seconds": time.perf_counter() - start}


def design_loop(params: InfanteParameters, spec: LoopSpec, speeds=DEFAULT_SPEEDS, log=print) -> dict:
    """Point designs at ``speeds`` [m/s], each solved on its own; and how much the gains vary."""
    family = PlantFamily(params)
    points = []
    for speed in sorted(float(s) for s in speeds):
        point = design_point(params, spec, speed, family)
        points.append(point)
        log(f"  {spec.name:8s} u = {speed:4.2f} m/s: gamma {point['gamma_lmi']:.4f} (Hamiltonian "
            f"{point['gamma_hamiltonian']:.4f}, full order {point['gamma_full_order']:.4f}) "
            f"in {point['seconds']:.2f} s")
    return {"spec": dataclasses.asdict(spec), "points": points,
            "gain_variation_rel": gain_variation(points[0]["K"], points[-1]["K"])}


def gain_variation(K_low, K_high, floor: float = 0.01) -> float:
    """Largest relative change of a gain entry between two designs.

    Each entry's change is divided by the larger of its two magnitudes; entries smaller than
    ``floor`` times the matrix's largest entry (in both designs) are left out (a relative change
    of a near-zero entry means nothing).

    >>> gain_variation([[1.0, 0.0]], [[1.5, 0.0]])
    0.3333333333333333
    """
    a, b = np.asarray(K_low, dtype=float), np.asarray(K_high, dtype=float)
    scale = np.maximum(np.abs(a), np.abs(b))
    keep = scale > floor * float(np.max(scale))
    return float(np.max(np.abs(b - a)[keep] / scale[keep])) if np.any(keep) else 0.0


def check_fine_grid(params: InfanteParameters, spec: LoopSpec, points: list[dict], step: float = 0.05) -> dict:
    """Frozen-speed closed loops of the interpolated controller against the plant linearized there.

    The generalized plant at each grid speed carries that speed's weights and filter; the gain
    is the interpolated one, and the filter the interpolated filter (as the velocity form flies them).
    ``stable`` and ``gamma`` are the design problem's (the design lag, shifted by the decay rate:
    stable means every pole left of -decay_rate), ``stable_unshifted`` the plant's as it is. The
    plant is linearized at each grid speed exactly (not snapped to the family's grid).
    """
    family = PlantFamily(params, grid_step=None)
    lo, hi = points[0]["speed"], points[-1]["speed"]
    speeds = np.round(np.arange(lo, hi + 1e-9, step), 6)
    rows = []
    for speed in speeds:
        A, B = loop_model(family, spec, float(speed))
        wf = interpolate_gain(points, float(speed), "filter_rad_s")
        K = interpolate_gain(points, float(speed))
        gp = with_filter(design_plant(spec, A, B, float(speed)), spec, wf)
        Acl, Bcl, Ccl, Dcl = gp.closed_loop(K)
        stable = hinf.is_stable(Acl)
        actual = with_filter(generalized_plant(spec, A, B, float(speed)), spec, wf).closed_loop(K)[0]
        rows.append({"speed": float(speed), "stable": stable, "stable_unshifted": hinf.is_stable(actual),
                     "gamma": hinf.hinf_norm_hamiltonian(Acl, Bcl, Ccl, Dcl) if stable else math.inf})
    return {"step": step, "all_stable": all(r["stable"] for r in rows),
            "all_stable_unshifted": all(r["stable_unshifted"] for r in rows),
            "worst_gamma": max(r["gamma"] for r in rows), "points": rows}


def with_filter(gp: hinf.GeneralizedPlant, spec: LoopSpec, filter_rad_s: float) -> hinf.GeneralizedPlant:
    """``gp`` with its shaping filters set to ``filter_rad_s`` [rad/s] (the interpolated controller's)."""
    m = gp.B2.shape[1]
    A, B2 = gp.A.copy(), gp.B2.copy()
    A[-m:, -m:] = -filter_rad_s * np.eye(m)
    B2[-m:, :] = filter_rad_s * np.eye(m)
    return dataclasses.replace(gp, A=A, B2=B2)


def _versions() -> dict:
    import clarabel
    import cvxpy
    import scipy

    return {"cvxpy": cvxpy.__version__, "clarabel": clarabel.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__}


def design_bank(params: InfanteParameters, speeds=None, log=print, check_step: float = 0.05) -> dict:
    """Both loops at ``speeds`` (None: each loop's own ``spec.speeds``), certified and checked on a fine grid.

    Returns the bank document; its ``speeds`` are every design speed of either loop (the first
    and the last bound the schedule).
    """
    start = time.perf_counter()
    specs = (VERTICAL, HEADING)
    if speeds is not None:
        specs = tuple(dataclasses.replace(spec, speeds=tuple(float(u) for u in speeds)) for spec in specs)
    every = sorted({float(u) for spec in specs for u in spec.speeds})
    if any(spec.speeds[0] != every[0] or spec.speeds[-1] != every[-1] for spec in specs):
        raise InputError(f"both loops must span the same speed range; got {[spec.speeds for spec in specs]}")
    bank = {"format_version": BANK_FORMAT_VERSION, "plant_hash": params.hash(), "speeds": every,
            "solver": hinf.SOLVER, "algorithm": "Gahinet-Apkarian projected LMIs; SOF by cone complementarity "
            "linearization (El Ghaoui, Oustry, Ait Rami 1997) with bisection on gamma; V-K polishing; "
            "every point on its own (no warm start)",
            "versions": _versions(), "loops": {}}
    for spec in specs:
        loop = design_loop(params, spec, spec.speeds, log)
        loop["fine_grid"] = check_fine_grid(params, spec, loop["points"], check_step)
        log(f"  {spec.name:8s} fine grid every {check_step} m/s: all stable {loop['fine_grid']['all_stable']}, "
            f"worst gamma {loop['fine_grid']['worst_gamma']:.4f}")
        bank["loops"][spec.name] = loop
    bank["gain_variation_rel"] = {name: loop["gain_variation_rel"] for name, loop in bank["loops"].items()}
    bank["design_seconds"] = time.perf_counter() - start
    bank["content_hash"] = bank_hash(bank)
    return bank


def save_bank(bank: dict, path: Path | None = None) -> Path:
    """Write the bank document as JSON (default: the package's ``config/gs_bank.json``)."""
    path = Path(path) if path else BANK_FILE
    path.write_text(json.dumps(bank, indent=1, default=float) + "\n", encoding="utf-8")
    return path


