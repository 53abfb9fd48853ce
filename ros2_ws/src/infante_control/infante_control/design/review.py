"""Design review of both controllers (no rclpy): what MATLAB's MPC ``review()`` and ``diskmargin`` report.

Gain-scheduled controller, at each review speed: closed-loop poles of the frozen loop, disk
margins at the plant input and output (loop at a time and simultaneous) with the fins' 0.1 s
servo lag, delay margins, peak ``|S|`` and ``|T|``, gamma and the full-order gamma of the design
points; over the 0.05 m/s grid the spectral radius of the sampled velocity-form loop and the
worst simultaneous input disk margin; the LPV rate bound (:mod:`.lpv`).

MPC (each preset), at each review speed: its *unconstrained linear equivalent*. With no
constraint active the QP's solution is linear in the data, v = -H^-1 q with q linear in
[x_hat; y; r; r_rate; u_prev] (:class:`~infante_control.mpc.linear_mpc.LinearMpc` folds that
map into one matrix), so the MPC with its Kalman estimator is an LTI controller K(z). Closed on
the MPC's own model (the seed's A, B at its Ts), its poles say whether the tuning is stable
before any constraint is reached; closed on the plant with the fin lag, its margins (disk and
delay, per channel below Nyquist). Also the
QP Hessian's definiteness, conflicts among the constraints, and the steady-state offset of the
unconstrained loop to a depth step and to a constant input disturbance.

Frames and units: vertical loop states [w, q, z, theta] (body FRD, NED depth), fins [bow,
stern] [rad]; heading loop [v, r, psi], rudder [rad]; poles [1/s] (continuous equivalents
s = ln(z) / Ts for sampled loops); delays [s]; speeds [m/s].
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np

from infante_control.common.autopilot import PlantFamily
from infante_control.common.lti import zoh_discretize
from infante_control.design import analysis, lpv
from infante_control.design.bank_design import HEADING, VERTICAL, LoopSpec, gain_variation
from infante_control.mpc.autopilot import MpcAutopilot, MpcPreset
from infante_control.mpc.linear_mpc import LinearMpc

REVIEW_SPEEDS = (1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5)
GRID_STEP = 0.05
#: Frequencies of the figures (coarser than the analysis grid: the HTML's curves) [rad/s].
PLOT_OMEGA = np.logspace(-3, 2, 300)


def _complex_list(values) -> list[list[float]]:
    return [[float(v.real), float(v.imag)] for v in sorted(values, key=lambda c: (-c.real, c.imag))]


# ---------------------------------------------------------------------- gain scheduling
def gs_point_review(family: PlantFamily, spec: LoopSpec, points: list[dict], speed: float) -> dict:
    """Poles, margins and peaks of the frozen loop at ``speed`` (fin lag included)."""
    loop = analysis.frozen_loop(family, spec, points, speed)
    poles = analysis.closed_loop_poles(loop)
    return {"speed_mps": speed, "poles": _complex_list(poles), "max_real_pole": float(np.max(poles.real)),
            "margins": analysis.margins(loop),
            "spectral_radius_sampled": analysis.spectral_radius(
                analysis.discrete_closed_loop(spec, points, family, speed))}


def gs_review(family: PlantFamily, bank: dict, grid_step: float = GRID_STEP, sample_time_s: float = 0.1,
              quick: bool = False) -> dict:
    """The gain-scheduled controller's review (both loops); the grid figures every ``grid_step`` m/s.

    Besides the frozen continuous loop (poles, margins): the sampled loop as flown at
    ``sample_time_s`` (the node's own controller matrices, the plant under ZOH with the fin lag):
    its spectral radius and disk margins on the grid, its discrete-time LPV rate bound against
    the rate the speed filter lets the scheduled speed change at, and the slowest full-range
    speed triangle it does not survive (a counter-example above the bound).

    The LPV certificates are always solved on the 0.05 m/s grid (``GRID_STEP``) and checked on a
    finer one, whatever ``grid_step`` the figures use (a coarser LMI grid gives a certificate
    that fails between its points, which the check would rightly flag). ``quick``: the
    certificates are sought at the rate the speed filter allows only, not bisected for the
    largest (what the claim needs, in a fifth of the time).
    """
    from infante_control.scheduled.autopilot import SPEED_FILTER_S

    loops = {}
    for spec in (VERTICAL, HEADING):
        loop = bank["loops"][spec.name]
        points = loop["points"]
        grid = np.round(np.arange(points[0]["speed"], points[-1]["speed"] + 1e-9, grid_step), 6)
        rho = {float(u): analysis.spectral_radius(analysis.discrete_closed_loop(spec, points, family, float(u),
                                                                                sample_time_s)) for u in grid}
        frozen = {float(u): analysis.frozen_loop(family, spec, points, float(u)) for u in grid}
        dm_in = {u: analysis.margins(f)["input"]["disk_margin_simultaneous"] for u, f in frozen.items()}
        sampled = {float(u): analysis.sampled_margins(family, spec, points, float(u), sample_time_s) for u in grid}
        tau = {u: slowest_time_constant_s(f) for u, f in frozen.items()}
        speed_range = (points[0]["speed"], points[-1]["speed"])
        required = lpv.scheduling_rate_limit_mps2(speed_range, SPEED_FILTER_S)
        loops[spec.name] = {
            "design_points": [{k: p[k] for k in ("speed", "gamma_lmi", "gamma_full_order", "gamma_hamiltonian",
                                                   "filter_rad_s")} for p in points],
            "gain_variation_rel": gain_variation(points[0]["K"], points[-1]["K"]),
            "spectral_radius_max": max(rho.values()), "spectral_radius_by_speed": rho,
            "disk_margin_input_simultaneous_min": min(dm_in.values()), "disk_margin_input_by_speed": dm_in,
            "sampled_disk_margin_input_min": min(m["input"]["disk_margin_simultaneous"] for m in sampled.values()),
            "sampled_disk_margin_output_min": min(m["output"]["disk_margin_simultaneous"] for m in sampled.values()),
            "sampled_disk_margin_input_by_speed": {u: m["input"]["disk_margin_simultaneous"]
                                                   for u, m in sampled.items()},
            "sampled_disk_margin_output_by_speed": {u: m["output"]["disk_margin_simultaneous"]
                                                    for u, m in sampled.items()},
            "slowest_time_constant_s": max(tau.values()), "slowest_time_constant_by_speed_s": tau,
            "points": [gs_point_review(family, spec, points, s) for s in REVIEW_SPEEDS],
            "lpv": lpv.rate_bound(family, spec, points, GRID_STEP, **({"rate_max": required} if quick else {})),
            "lpv_discrete": lpv.discrete_rate_bound(family, spec, points, sample_time_s, step=GRID_STEP,
                                                    rate_max=required if quick else DISCRETE_RATE_CEILING_MPS2,
                                                    required_rate_mps2=required),
            "lpv_quick": quick,
            "speed_filter_time_constant_s": SPEED_FILTER_S, "scheduling_rate_limit_mps2": required,
            "periodic_speed": lpv.slowest_destabilizing_triangle(family, spec, points, sample_time_s)}
    return loops


def slowest_time_constant_s(loop: analysis.FrozenLoop) -> float:
    """-1 / max Re(pole) of the frozen continuous loop [s] (inf when a pole is not in the left half plane)."""
    worst = float(np.max(analysis.closed_loop_poles(loop).real))
    return -1.0 / worst if worst < 0 else math.inf


#: Ceiling of the discrete-time rate bisection [m/s^2]: ten times what the speed filter lets the
#: scheduled speed do, and above the full-range triangles that diverge (a bound cannot pass them).
DISCRETE_RATE_CEILING_MPS2 = 10.0
#: What the review holds the gain-scheduled loops to (the claims in the README).
SAMPLED_DISK_MARGIN_MIN = 0.5
VERTICAL_TIME_CONSTANT_MAX_S = 5.0


def checks(doc: dict) -> list[dict]:
    """Every claim the review makes, each with its value, its bound and whether it holds.

    A failed check is a claim of the README that the design does not meet; ``review_design.py``
    flags it in the JSON and the HTML and exits 4.
    """
    out = []

    def claim(name: str, holds: bool, value, bound: str, what: str) -> None:
        out.append({"check": name, "holds": bool(holds), "value": value, "bound": bound, "claim": what})

    for name, loop in doc["gs"].items():
        claim(f"gs.{name}.sampled_stable", loop["spectral_radius_max"] < 1.0, loop["spectral_radius_max"], "< 1",
              "the sampled loop as flown is stable at every frozen speed of the grid")
        claim(f"gs.{name}.sampled_disk_margin_input", loop["sampled_disk_margin_input_min"] >= SAMPLED_DISK_MARGIN_MIN,
              loop["sampled_disk_margin_input_min"], f">= {SAMPLED_DISK_MARGIN_MIN}",
              "simultaneous disk margin at the fins of the sampled loop with the fin lag, every grid speed")
        d = loop["lpv_discrete"]
        claim(f"gs.{name}.discrete_lpv_certificate", d["certified"] and d["fine_grid_worst_eigenvalue"] < 0,
              d["fine_grid_worst_eigenvalue"], "< 0 on the fine grid",
              f"a parameter-dependent Lyapunov function of the sampled loop certifies |dU/dt| <= "
              f"{d['rate_bound_mps2']:.3g} m/s^2")
        claim(f"gs.{name}.discrete_lpv_covers_speed_filter", d["covers_required"], d["rate_bound_mps2"],
              f">= {d['required_rate_mps2']:.3g} m/s^2",
              "the certified rate covers every rate the speed filter lets the scheduled speed reach")
        bad = loop["periodic_speed"]["slowest_unstable"]
        claim(f"gs.{name}.no_counterexample_below_bound", bad is None or bad["rate_mps2"] > d["rate_bound_mps2"],
              None if bad is None else bad["rate_mps2"], f"> {d['rate_bound_mps2']:.3g} m/s^2",
              "no full-range speed triangle at or below the certified rate diverges (a bound above a "
              "counter-example would be a wrong proof)")
        c = loop["lpv"]
        if c.get("certified"):
            claim(f"gs.{name}.continuous_lpv_fine_grid", c["fine_grid_worst_eigenvalue"] < 0,
                  c["fine_grid_worst_eigenvalue"], "< 0",
                  f"the continuous interpolated loop's certificate at {c['rate_bound_mps2']:.3g} m/s^2 holds "
                  "between its grid speeds")
    if "vertical" in doc["gs"]:
        tau = doc["gs"]["vertical"]["slowest_time_constant_s"]
        claim("gs.vertical.slowest_time_constant", tau <= VERTICAL_TIME_CONSTANT_MAX_S, tau,
              f"<= {VERTICAL_TIME_CONSTANT_MAX_S} s", "the slowest vertical closed-loop mode at every grid speed")
    for name, mpc in doc["mpc"].items():
        if name == "seed":
            claim("mpc.seed.reproduces_unstable_pair", not mpc["vertical_stable_at_2mps"],
                  mpc["vertical_unstable_poles_at_2mps"], "an unstable pair",
                  "the seed's tuning, unconstrained, is unstable at 2 m/s as the paper's eigenvalues say")
        else:
            claim(f"mpc.{name}.stable_all_speeds", mpc["stable_all_speeds"], mpc["stable_all_speeds"], "True",
                  "the unconstrained linear equivalent is stable at every review speed, both loops")
    return out


# ---------------------------------------------------------------------- MPC
@dataclasses.dataclass(frozen=True)
class MpcLinearLaw:
    """The unconstrained MPC as an LTI controller: u = F w, x_hat+ = N w + Ba u, w = [x_hat; y; r; r'; u_prev]."""

    F: np.ndarray
    N: np.ndarray
    Ba: np.ndarray
    slices: tuple[slice, ...]
    hessian: np.ndarray
    sample_time_s: float


def mpc_linear_law(mpc: LinearMpc) -> MpcLinearLaw:
    """The first move of the unconstrained QP solution, as a matrix on the step's data (condensed form)."""
    if mpc.settings.qp_form != "condensed":
        mpc = LinearMpc(mpc.model, dataclasses.replace(mpc.settings, qp_form="condensed"))
    problem = mpc.problem
    nu, m, na = problem.qp.dims.nu, mpc.m, mpc.n + mpc.nd
    H = problem.condensed.hessian
    H_uu = H[:nu, :nu]
    M = problem.step_matrix[:, :-1]
    Q_u = M[:nu]  # the gradient's input part (its constant part is on the slack only)
    F = -np.linalg.solve(H_uu, Q_u)[:m]
    N = M[-na:]
    return MpcLinearLaw(F, N, mpc.Ba, problem.w_slices, H, mpc.settings.sample_time_s)


def mpc_controller(law: MpcLinearLaw) -> control.StateSpace:
    """K(z): y_meas -> u (reference 0), state [x_hat; u_prev], sample time Ts (positive feedback)."""
    sx, sy, _, _, su = law.slices
    Fx, Fy, Fu = law.F[:, sx], law.F[:, sy], law.F[:, su]
    Nx, Ny, Nu = law.N[:, sx], law.N[:, sy], law.N[:, su]
    Ba = law.Ba
    A = np.block([[Nx + Ba @ Fx, Nu + Ba @ Fu], [Fx, Fu]])
    B = np.vstack([Ny + Ba @ Fy, Fy])
    C = np.hstack([Fx, Fu])
    return control.ss(A, B, C, Fy, law.sample_time_s)


def _sampled_plant(A: np.ndarray, B: np.ndarray, C: np.ndarray, ts: float, lag_s: float) -> control.StateSpace:
    """The plant (optionally with the fins' first-order lag) under ZOH at ``ts``."""
    n, m = B.shape
    if lag_s > 0:
        A = np.block([[A, B], [np.zeros((m, n)), -np.eye(m) / lag_s]])
        B = np.vstack([np.zeros((n, m)), np.eye(m) / lag_s])
        C = np.hstack([C, np.zeros((C.shape[0], m))])
    Ad, Bd = zoh_discretize(A, B, ts)
    return control.ss(Ad, Bd, C, np.zeros((C.shape[0], m)), ts)


def mpc_loop_parts(autopilot: MpcAutopilot, loop: str, speed: float):
    """(model, settings, the QP object, its linear law, K(z)) of one MPC loop at ``speed``."""
    model = autopilot._vertical_model(speed) if loop == "vertical" else autopilot._heading_model(speed)
    settings = autopilot.preset.vertical if loop == "vertical" else autopilot.preset.heading
    mpc = LinearMpc(model, settings)
    law = mpc_linear_law(mpc)
    return model, settings, mpc, law, mpc_controller(law)


def mpc_loops_with_lag(autopilot: MpcAutopilot, loop: str, speed: float, lag_s: float):
    """The negative-feedback loops (input, output) of the unconstrained MPC on the plant with the fin lag."""
    model, settings, _, _, K = mpc_loop_parts(autopilot, loop, speed)
    lagged = _sampled_plant(model.A, model.B, model.C_meas, settings.sample_time_s, lag_s)
    return {"input": -(K * lagged), "output": -(lagged * K)}


def mpc_point_review(autopilot: MpcAutopilot, loop: str, speed: float, lag_s: float) -> dict:
    """The unconstrained MPC of one loop at ``speed``: poles on its own model, margins on the plant with lag."""
    model, settings, mpc, law, K = mpc_loop_parts(autopilot, loop, speed)
    ts = settings.sample_time_s
    own = _sampled_plant(model.A, model.B, model.C_meas, ts, 0.0)
    cl = control.feedback(own, K, sign=+1)
    z = np.linalg.eigvals(cl.A)
    s = np.log(z.astype(complex)) / ts
    rho = float(np.max(np.abs(z)))
    nu = mpc.problem.qp.dims.nu
    hess_eig = np.linalg.eigvalsh((law.hessian[:nu, :nu] + law.hessian[:nu, :nu].T) / 2)
    # steady state of the unconstrained loop: a unit step of the first controlled output's reference
    ref_gain = _reference_offset(law, own, model)
    out = {"speed_mps": speed, "sample_time_s": ts, "stable": rho < 1.0, "spectral_radius": rho,
           "poles_s": _complex_list(s[np.abs(z) > 1e-9]), "max_real_pole_s": float(np.max(s.real)),
           "unstable_poles_s": _complex_list(s[np.abs(z) >= 1.0]),
           "hessian_min_eigenvalue": float(hess_eig[0]), "hessian_condition": float(hess_eig[-1] / hess_eig[0])
           if hess_eig[0] > 0 else math.inf, "hessian_positive_definite": bool(hess_eig[0] > 0),
           "constraint_conflicts": constraint_conflicts(model, settings),
           "steady_state_offset_reference": ref_gain}
    if rho < 1.0:
        lagged = _sampled_plant(model.A, model.B, model.C_meas, ts, lag_s)
        cl_lag = control.feedback(lagged, K, sign=+1)
        lag_rho = float(np.max(np.abs(np.linalg.eigvals(cl_lag.A))))
        out["spectral_radius_with_lag"] = lag_rho
        if lag_rho < 1.0:
            omega = np.logspace(-4, math.log10(0.99 * math.pi / ts), 800)
            out["margins"] = analysis.loop_margins({"input": -(K * lagged), "output": -(lagged * K)}, omega)
    return out


def _reference_offset(law: MpcLinearLaw, plant: control.StateSpace, model) -> float | None:
    """1 - (steady-state first output) for a unit step of its reference (0: offset-free), or None if unstable."""
    sx, sy, sr, _, su = law.slices
    n = plant.A.shape[0]
    Fx, Fy, Fr, Fu = law.F[:, sx], law.F[:, sy], law.F[:, sr], law.F[:, su]
    Nx, Ny, Nr, Nu = law.N[:, sx], law.N[:, sy], law.N[:, sr], law.N[:, su]
    Ad, Bd, C = plant.A, plant.B, plant.C
    Ba = law.Ba
    # state [x; x_hat; u_prev]; u = Fx xh + Fy C x + Fr r + Fu up
    A = np.block([[Ad + Bd @ Fy @ C, Bd @ Fx, Bd @ Fu],
                  [(Ny + Ba @ Fy) @ C, Nx + Ba @ Fx, Nu + Ba @ Fu],
                  [Fy @ C, Fx, Fu]])
    r = np.zeros(Fr.shape[1])
    r[0] = 1.0
    B = np.concatenate([Bd @ Fr @ r, (Nr + Ba @ Fr) @ r, Fr @ r])
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return None
    x_ss = np.linalg.solve(np.eye(A.shape[0]) - A, B)
    return float(1.0 - (model.C_y @ x_ss[:n])[0])


def constraint_conflicts(model, settings) -> list[str]:
    """Constraints that cannot all hold, or that the trim itself violates (MATLAB review's checks)."""
    out = []
    for i, (lo, hi) in enumerate(zip(model.u_min, model.u_max)):
        if not lo < 0.0 < hi:
            out.append(f"input {i}: the trim (0) is not strictly inside [{lo:.4g}, {hi:.4g}]")
    for i, d in enumerate(model.du_max):
        if d <= 0:
            out.append(f"input {i}: rate limit {d:.4g} per step is not positive")
    for i, lim in enumerate(settings.soft_limits):
        if lim <= 0:
            out.append(f"soft output {i}: limit {lim:.4g} is not positive (the trim violates it)")
    if settings.control_horizon > settings.prediction_horizon:
        out.append("control horizon longer than the prediction horizon")
    return out


def mpc_review(params, preset_name: str, preset: MpcPreset, family: PlantFamily) -> dict:
    """One MPC preset's review at every review speed, both loops."""
    autopilot = MpcAutopilot(params, preset)
    loops = {}
    for loop in ("vertical", "heading"):
        loops[loop] = [mpc_point_review(autopilot, loop, speed, params.fin_time_constant) for speed in REVIEW_SPEEDS]
    vertical = loops["vertical"]
    at_2 = next(p for p in vertical if abs(p["speed_mps"] - 2.0) < 1e-9)
    return {"preset": preset_name, "description": preset.description, "loops": loops,
            "stable_all_speeds": all(p["stable"] for ps in loops.values() for p in ps),
            "vertical_poles_at_2mps": at_2["poles_s"], "vertical_unstable_poles_at_2mps": at_2["unstable_poles_s"],
            "vertical_stable_at_2mps": at_2["stable"]}


def review(params, bank: dict, presets: dict[str, MpcPreset], grid_step: float = GRID_STEP,
           quick: bool = False) -> dict:
    """The whole review document (JSON-ready apart from numpy floats: see ``json_ready``)."""
    family = PlantFamily(params, grid_step=None)  # the plant at each speed asked, not snapped to a grid
    gs = gs_review(family, bank, grid_step, quick=quick)
    mpc = {name: mpc_review(params, name, preset, family) for name, preset in presets.items()}
    seed = mpc.get("seed")
    doc = {
        "gs_gain_variation_rel": max(loop["gain_variation_rel"] for loop in gs.values()),
        "gs_spectral_radius_max": max(loop["spectral_radius_max"] for loop in gs.values()),
        "gs_disk_margin_input_min": min(loop["disk_margin_input_simultaneous_min"] for loop in gs.values()),
        "lpv_rate_bound_mps2": min(loop["lpv"]["rate_bound_mps2"] for loop in gs.values()),
        "lpv_quadratically_stable": all(loop["lpv"].get("quadratically_stable", False) for loop in gs.values()),
        "mpc_seed_unconstrained_poles": seed["vertical_poles_at_2mps"] if seed else None,
        "mpc_seed_unstable_poles": seed["vertical_unstable_poles_at_2mps"] if seed else None,
        "mpc_seed_stable": seed["vertical_stable_at_2mps"] if seed else None,
        "plant_hash": params.hash(), "bank_content_hash": bank.get("content_hash"),
        "fin_lag_s": params.fin_time_constant, "review_speeds_mps": list(REVIEW_SPEEDS), "grid_step_mps": grid_step,
        "gs_sampled_disk_margin_input_min": min(loop["sampled_disk_margin_input_min"] for loop in gs.values()),
        "gs_vertical_slowest_time_constant_s": gs["vertical"]["slowest_time_constant_s"],
        "lpv_discrete_rate_bound_mps2": min(loop["lpv_discrete"]["rate_bound_mps2"] for loop in gs.values()),
        "gs": gs, "mpc": mpc}
    doc["checks"] = checks(doc)
    doc["failed_checks"] = [c["check"] for c in doc["checks"] if not c["holds"]]
    doc["all_checks_hold"] = not doc["failed_checks"]
    return doc
