"""Gain-scheduled H-infinity control: design certificates, bank, velocity form, nonlinear cases."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from infante_control.common.autopilot import PlantFamily
from infante_control.design import hinf
from infante_control.design.bank_design import (
    HEADING,
    VERTICAL,
    check_fine_grid,
    design_loop,
    design_plant,
)
from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
from infante_control.scheduled.autopilot import GsAutopilot
from infante_control.scheduled.bank import BankError, load_bank
from infante_control.scheduled.velocity_form import VelocityFormLoop, original_matrices
from infante_missions.closed_loop import run
from infante_sim.params import load_parameters
from infante_sim.simulator import Simulator

warnings.filterwarnings("ignore", message="Solution may be inaccurate")


#: The bank of the seed's three depth-loop measurements, kept beside the bank for comparison
THREE_MEASUREMENT_BANK = Path(__file__).resolve().parent.parent / "ros2_ws" / "src" / "infante_control" / "config" \
    / "gs_bank_three_measurements.json"
#: The depth loop's measured outputs: depth, pitch, pitch rate and heave velocity (the bank's spec)
N_VERTICAL = len(VERTICAL.measured)


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def bank(params):
    return load_bank(params=params)


@pytest.fixture(scope="module")
def reduced_design(params):
    """The design in a reduced form (two speeds) run inside the test suite."""
    return design_loop(params, VERTICAL, speeds=(1.5, 2.0), log=lambda *_: None)


def test_design_is_certified_independently(params, reduced_design):
    family = PlantFamily(params)
    for point in reduced_design["points"]:
        gp = design_plant(VERTICAL, *family.vertical(point["speed"]), point["speed"])
        A, B, C, D = gp.closed_loop(np.array(point["K"]))
        assert hinf.is_stable(A)
        ham = hinf.hinf_norm_hamiltonian(A, B, C, D)
        assert ham == pytest.approx(point["gamma_lmi"], rel=1e-3)  # LMI bound is tight
        assert hinf.hinf_norm_sweep(A, B, C, D) <= ham * (1 + 1e-4)  # a sweep is a lower bound (to bisection tol)
        assert point["gamma_full_order"] <= point["gamma_lmi"] * (1 + 1e-6)  # full order is a lower bound
        # an independent full-order design: python-control's Riccati hinfsyn (SLICOT). It needs
        # D21 of full row rank; the integrator and filter states are measured without noise, so
        # a 1e-4 noise channel regularizes it (which can only raise gamma, towards the LMI's)
        import control

        p_meas, m = gp.C2.shape[0], gp.B2.shape[1]
        B1 = np.hstack([gp.B1, np.zeros((gp.n, p_meas))])
        D11 = np.hstack([gp.D11, np.zeros((gp.C1.shape[0], p_meas))])
        D21 = np.hstack([gp.D21, 1e-4 * np.eye(p_meas)])
        P = control.ss(gp.A, np.hstack([B1, gp.B2]), np.vstack([gp.C1, gp.C2]),
                       np.block([[D11, gp.D12], [D21, np.zeros((p_meas, m))]]))
        _, _, gam_riccati, _ = control.hinfsyn(P, p_meas, m)
        # two routes agree: to 1 % on the stable plant; on the depth loop's problem shifted by its decay
        # rate (two unstable integrator poles at +0.2) the LMI's full-order figure sits 4 % above
        # Riccati's (0.2993 / 0.2872 at 1.5 m/s): still a bound the reduced order is above
        assert gam_riccati == pytest.approx(point["gamma_full_order"], rel=0.05)
        assert gam_riccati <= point["gamma_full_order"] * (1 + 1e-3)
        assert point["gamma_lmi"] >= gam_riccati  # the reduced order is never below the full order


def test_rerunning_the_design_gives_the_bank_within_tolerance(bank, reduced_design):
    stored = {p["speed"]: p for p in bank["loops"]["vertical"]["points"]}
    for point in reduced_design["points"]:
        ref = stored[point["speed"]]
        assert point["gamma_lmi"] == pytest.approx(ref["gamma_lmi"], rel=0.02)


def test_bank_is_certified_on_a_fine_grid(params, bank):
    for name, spec in (("vertical", VERTICAL), ("heading", HEADING)):
        loop = bank["loops"][name]
        family = PlantFamily(params)
        for p in loop["points"]:  # recomputed here, not the bank's own flags
            gp = design_plant(spec, *(family.vertical(p["speed"]) if name == "vertical"
                                      else family.horizontal(p["speed"])), p["speed"])
            A, B, C, D = gp.closed_loop(np.array(p["K"]))
            assert np.max(np.linalg.eigvals(A).real) < -1e-3
            assert hinf.hinf_norm_hamiltonian(A, B, C, D) == pytest.approx(p["gamma_lmi"], rel=1e-3)
            assert p["gamma_full_order"] <= p["gamma_lmi"] * (1 + 1e-6)
        check = check_fine_grid(params, spec, loop["points"], step=0.05)
        assert check["all_stable"] and check["all_stable_unshifted"] and len(check["points"]) == 31
        # between the design points the interpolated controller is at most 10 % worse than the worst
        # point (measured 0.436 against 0.397 for the depth loop's decay-rate problem, at 1.1 m/s; the
        # heading loop's worst is a design point)
        worst_point = max(p["gamma_lmi"] for p in loop["points"])
        assert check["worst_gamma"] <= worst_point * 1.15
        # measured 0.397 (the depth loop's problem shifted by its 0.2 1/s decay rate) / 0.357 (heading)
        assert worst_point <= {"vertical": 0.41, "heading": 0.37}[name]


def test_bank_for_another_plant_is_refused_naming_both_hashes(params, tmp_path):
    other = params.replace(mass=params.mass * 1.05)
    with pytest.raises(BankError) as info:
        load_bank(params=other)
    assert other.hash() in str(info.value) and params.hash() in str(info.value)


def _velocity_form_error(point, ts):
    """Largest difference between the velocity form and the LTI point design, relative to the command."""
    K, wf = np.array(point["K"]), point["filter_rad_s"]
    n_meas = K.shape[1] - 4  # [K_y, K_i (2), K_f (2)]
    loop = VelocityFormLoop([point], n_meas, 2, None, ts, u_limit=10.0, rate_limit=1e3, error_limit=1e3, n_int=2)
    A, B, C = original_matrices(K, n_meas, 2, wf, n_int=2)
    sysd = scipy.signal.cont2discrete((A, B, C, np.zeros((2, n_meas + 2))), ts, method="zoh")
    t = np.arange(0, 20, ts)
    y = np.stack([0.01 * np.sin(0.7 * t), 0.002 * np.sin(1.3 * t + 0.3), 0.003 * np.cos(0.9 * t),
                  0.004 * np.sin(1.1 * t + 0.5)][:n_meas], axis=1)
    e = np.stack([0.02 * np.sin(0.4 * t), 0.003 * np.cos(0.6 * t)], axis=1)
    x = np.zeros(4)
    u_ref = []
    for k in range(len(t)):  # inputs of the original realization: [y; e]
        u_ref.append(sysd[2] @ x)
        x = sysd[0] @ x + sysd[1] @ np.concatenate([y[k], e[k]])
    u_vel = []
    loop.y_prev = np.zeros(n_meas)
    for k in range(len(t)):
        u_vel.append(loop.u)
        loop.step(point["speed"], y[k], e[k])
    return float(np.max(np.abs(np.array(u_ref) - np.array(u_vel))) / np.max(np.abs(u_ref)))


def test_velocity_form_equals_the_point_design_at_frozen_speed(bank):
    """The linearization property: at a frozen speed, velocity form == the LTI point design, to the
    discretization error (ZOH of y against of y'), which is first order in Ts: measured 2.8 % at
    0.01 s, 1.44 % at 0.005 s."""
    point = bank["loops"]["vertical"]["points"][2]
    coarse, fine = _velocity_form_error(point, 0.01), _velocity_form_error(point, 0.005)
    assert coarse < 0.04
    assert fine == pytest.approx(coarse / 2, rel=0.1)


def test_an_unsaturated_sample_is_the_discretized_systems_matrix_product(bank):
    """While nothing saturates, a sample is [eta; u] <- M [eta; u; y'; e] (numpy's dense product, a different
    method from the flown kernel's row sums), with y' the measurements' backward difference, the
    feed-forward's change added to the command sent last, and the errors as given: over dispersed
    speeds, measurements, errors and feed-forwards small enough to keep every fin off its stops and its
    rate, both loops, to 1e-12; no sample reports saturation."""
    rng = np.random.default_rng(7)
    v, h = bank["loops"]["vertical"], bank["loops"]["heading"]
    for points, n_meas, m, error_limit, n_int in [(v["points"], N_VERTICAL, 2, (2.0, 0.2), 2),
                                                  (h["points"], 2, 1, math.inf, 1)]:
        loop = VelocityFormLoop(points, n_meas, m, None, 0.1, 0.4363, 0.5236, error_limit, n_int=n_int)
        y_prev, ff_prev = None, np.zeros(m)
        for k in range(2000):
            if k % 50 == 0:
                loop.reset(u0=rng.uniform(-0.1, 0.1, m))
                y_prev, ff_prev = None, np.zeros(m)
                loop.ff_prev = None
            speed = float(rng.uniform(0.8, 2.7))
            y = rng.normal(0.0, 1e-4, n_meas)
            error = rng.normal(0.0, 1e-4, n_int)
            ff = rng.uniform(-1e-3, 1e-3, m)
            state = loop._x.copy()
            eta, u = state[:m], state[m:2 * m] + (ff - ff_prev)
            y_dot = np.zeros(n_meas) if y_prev is None else (y - y_prev) / 0.1
            expected = loop.matrix(speed) @ np.concatenate([eta, u, y_dot, error])
            command, saturated = loop.step(speed, y, error, ff)
            assert not saturated
            np.testing.assert_allclose(loop._x[:2 * m], expected, rtol=0, atol=1e-12)
            np.testing.assert_allclose(command, expected[m:], rtol=0, atol=1e-12)
            y_prev, ff_prev = y, ff


def test_a_wrong_sized_loop_input_is_named_not_read_past(bank):
    v = bank["loops"]["vertical"]
    loop = VelocityFormLoop(v["points"], N_VERTICAL, 2, None, 0.1, 0.4363, 0.5236, (2.0, 0.2), n_int=2)
    with pytest.raises(ValueError, match=f"{N_VERTICAL}, 2 and 2 entries.*\\(7,\\)"):
        loop.step(1.5, np.zeros(7), (0.0, 0.0))
    with pytest.raises(ValueError, match="error"):
        loop.step(1.5, np.zeros(N_VERTICAL), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="feedforward"):
        loop.step(1.5, np.zeros(N_VERTICAL), (0.0, 0.0), feedforward=(0.1, 0.1, 0.1))
    u, _ = loop.step(1.5, np.zeros(N_VERTICAL), (0.0, 0.0))
    assert np.all(np.isfinite(u))


def test_the_grid_cache_gives_the_matrices_a_loop_would_compute(bank):
    """The discretized grid is shared by loops built from the same points and arguments (one per run of a
    campaign): the same matrices as computed afresh, read-only, and never another bank's or sample time's."""
    import copy

    from infante_control.scheduled import velocity_form

    v = bank["loops"]["vertical"]

    def loop(points, ts=0.1):
        return VelocityFormLoop(points, N_VERTICAL, 2, None, ts, 0.4363, 0.5236, (2.0, 0.2), n_int=2)

    velocity_form._GRID_CACHE.clear()
    computed = loop(v["points"])
    cached = loop(copy.deepcopy(v["points"]))
    assert len(velocity_form._GRID_CACHE) == 1 and all(a is b for a, b in zip(cached._M, computed._M))
    velocity_form._GRID_CACHE.clear()
    fresh = loop(v["points"])
    for a, b in zip(fresh._M, cached._M):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="read-only"):
        cached._M[0][0, 0] = 1.0
    other = copy.deepcopy(v["points"])
    other[3]["K"] = (np.asarray(other[3]["K"]) * 1.01).tolist()
    changed = loop(other)
    assert not np.array_equal(changed.matrix(other[3]["speed"]), fresh.matrix(other[3]["speed"]))
    assert not np.array_equal(loop(v["points"], ts=0.05).matrix(1.5), fresh.matrix(1.5))


def test_no_transient_when_the_speed_changes_at_an_equilibrium(bank):
    """No trim values: at equilibrium (y' = 0, e = 0) a scheduling change leaves the fins alone."""
    v = bank["loops"]["vertical"]
    loop = VelocityFormLoop(v["points"], N_VERTICAL, 2, None, 0.1, 0.4363, 0.5236, (2.0, 0.2), n_int=2)
    loop.reset(u0=np.array([0.05, -0.03]))
    y = np.array([0.0, 0.02, 0.0, 0.01][:N_VERTICAL])
    loop.step(2.0, y, (0.0, 0.0))
    for speed in np.linspace(2.0, 1.0, 50):
        u, _ = loop.step(float(speed), y, (0.0, 0.0))
    np.testing.assert_allclose(u, [0.05, -0.03], atol=1e-12)


def gs_run(params, depth, speed, duration, init_speed=2.0, bank=None):
    sim = Simulator(params, dt=0.01, initial_depth=10.0, initial_speed=init_speed)
    return run(sim, GsAutopilot(params, bank), Guidance(depth, speed, None, 0.0), duration)["metrics"]


def test_seed_200m_dive_flies_with_the_fins_off_their_stops(params):
    """Measured: overshoot 0.19 m, pitch 0.267 rad, bow plane never saturated (it was for 380-403 s of
    480 with one integrator and a rate-limited depth command)."""
    m = gs_run(params, DepthProfile("step", depth_m=10.0, final_m=210.0, start_s=10.0), SpeedProfile(2.0), 480.0)
    assert m["depth_overshoot_m"] <= 1.0
    assert m["steady_state_error_m"] < 0.1
    assert m["pitch_max_abs_rad"] <= 0.35
    assert m["bow_saturation_time_s"] <= 0.05 * (480.0 - 10.0)
    assert m["stern_saturation_time_s"] <= 0.05 * (480.0 - 10.0)


def test_8m_change_while_the_speed_ramps_from_1_to_2_5(params):
    """Measured 0.01 % (0.93 % with the seed's three measurements, 2.55 % with the first two-integrator bank,
    1.6 % with the one-integrator bank, which held pitch offsets: see below)."""
    m = gs_run(params, DepthProfile("step", depth_m=10.0, final_m=18.0, start_s=20.0),
               SpeedProfile(1.0, 2.5, 10.0, 60.0), 150.0, init_speed=1.0)
    assert m["depth_overshoot_pct"] <= 3.0
    assert m["steady_state_error_m"] < 0.1
    assert math.isfinite(m["settling_time_s"])


# ---------------------------------------------------------------- the schedule itself
def _vertical_gains(bank) -> dict[float, np.ndarray]:
    return {p["speed"]: np.array(p["K"]) for p in bank["loops"]["vertical"]["points"]}


def test_interpolated_gain_is_the_convex_combination_of_its_two_neighbours(bank):
    """Computed here: K(1.1) = 0.6 K(1.0) + 0.4 K(1.25); K(2.35) = 0.6 K(2.25) + 0.4 K(2.5) (the depth loop
    is designed every 0.25 m/s); exact at the points."""
    from infante_control.scheduled.bank import interpolate_gain

    points = bank["loops"]["vertical"]["points"]
    K = _vertical_gains(bank)
    # a swapped weight shows only where neighbouring designs differ: every pair does
    assert np.max(np.abs(K[1.0] - K[1.25])) > 1e-2 and np.max(np.abs(K[2.25] - K[2.5])) > 1e-2
    np.testing.assert_allclose(interpolate_gain(points, 1.1), 0.6 * K[1.0] + 0.4 * K[1.25], rtol=0, atol=1e-12)
    np.testing.assert_allclose(interpolate_gain(points, 2.35), 0.6 * K[2.25] + 0.4 * K[2.5], rtol=0, atol=1e-12)
    for speed, gain in K.items():
        np.testing.assert_allclose(interpolate_gain(points, speed), gain, rtol=0, atol=1e-12)
    np.testing.assert_allclose(interpolate_gain(points, 0.7), K[1.0], rtol=0, atol=0)  # held beyond the ends
    np.testing.assert_allclose(interpolate_gain(points, 3.0), K[2.5], rtol=0, atol=0)


def test_the_loop_flies_the_gain_of_the_measured_speed(bank):
    """The discrete update at speed s is the ZOH (computed here) of the velocity form of K(s), not of K(2.0)."""
    import scipy.linalg

    from infante_control.scheduled.velocity_form import velocity_matrices

    v = bank["loops"]["vertical"]
    ts = 0.1
    loop = VelocityFormLoop(v["points"], N_VERTICAL, 2, None, ts, 0.4363, 0.5236, (2.0, 0.2), n_int=2)
    K = _vertical_gains(bank)
    wf = {p["speed"]: p["filter_rad_s"] for p in v["points"]}
    for speed, gain, filt in ((1.0, K[1.0], wf[1.0]),
                              (1.3, 0.8 * K[1.25] + 0.2 * K[1.5], 0.8 * wf[1.25] + 0.2 * wf[1.5]),
                              (2.5, K[2.5], wf[2.5])):
        A, B = velocity_matrices(gain, N_VERTICAL, 2, filt, 2)
        big = np.zeros((A.shape[0] + B.shape[1],) * 2)
        big[:A.shape[0], :A.shape[0]], big[:A.shape[0], A.shape[0]:] = A, B
        e = scipy.linalg.expm(big * ts)[:A.shape[0]]
        np.testing.assert_allclose(loop.matrix(speed), e, rtol=0, atol=1e-10)
    assert np.max(np.abs(loop.matrix(1.0) - loop.matrix(2.0))) > 1e-6


def test_the_autopilot_schedules_on_the_speed_through_the_water(params, bank):
    """Every step hands both loops the speed log's speed (not the ground speed), clipped to the bank's
    range and low-passed (SPEED_FILTER_S): computed here step by step."""
    from infante_core.samples import OdometrySample

    from infante_control.scheduled.autopilot import SPEED_FILTER_S

    ap = GsAutopilot(params, bank)
    seen = []
    for loop in (ap.vertical, ap.heading):
        inner = loop.step
        loop.step = lambda speed, y, e, *ff, inner=inner: (seen.append(speed), inner(speed, y, e, *ff))[1]
    sp = Guidance(DepthProfile("constant", depth_m=12.0), SpeedProfile(1.2)).update(0.0, 0.0, 0.0)
    expected, filtered = [], None
    for k, (ground, water) in enumerate(((1.5, 1.2), (2.0, 1.7), (0.5, 0.8), (2.6, 2.9))):
        meas = OdometrySample(0.1 * k, 0.0, 0.0, 10.0, 0.0, 0.01, 0.0, ground, 0.0, 0.0, 0.0, 0.0, 0.0)
        ap.step(meas.with_water_speed(water), sp)
        clipped = min(max(water, 1.0), 2.5)
        filtered = clipped if filtered is None else filtered + (clipped - filtered) * 0.1 / SPEED_FILTER_S
        expected += [filtered, filtered]
    np.testing.assert_allclose(seen, expected, rtol=0, atol=1e-12)


# ---------------------------------------------------------------- a schedule that schedules
def _frozen(bank, at):
    """The bank with every point replaced by the design at ``at`` m/s: one fixed controller."""
    import copy

    frozen = copy.deepcopy(bank)
    for loop in frozen["loops"].values():
        ref = next(p for p in loop["points"] if p["speed"] == at)
        for p in loop["points"]:
            p["K"], p["filter_rad_s"] = ref["K"], ref["filter_rad_s"]
    return frozen


def _ramp_case(params, bank):
    """8 m down at 1.0 m/s, the speed ramped to 2.5 m/s (70-130 s), 8 m up at 2.5 m/s: figures per step."""
    sim = Simulator(params, dt=0.01, initial_depth=10.0, initial_speed=1.0)
    guidance = Guidance(DepthProfile("steps", depth_m=10.0, steps=((5.0, 18.0), (150.0, 10.0))),
                        SpeedProfile(1.0, 2.5, 70.0, 130.0), None, 0.0)
    out = run(sim, GsAutopilot(params, bank, initial_speed=1.0), guidance, 230.0)
    o, a = out["odometry"], out["actuators"]
    slow = (o["t"] >= 5.0) & (o["t"] < 70.0)
    fins_fast = a["t"] >= 150.0
    return {"overshoot_slow_pct": float((np.max(o["z"][slow]) - 18.0) / 8.0 * 100.0),
            "fin_rms_fast_rad": float(np.sqrt(np.mean(a["bow"][fins_fast] ** 2 + a["stern"][fins_fast] ** 2))),
            "final_error_m": float(abs(o["z"][-1] - 10.0))}


def test_the_same_controller_frozen_at_one_speed_does_measurably_worse_on_the_ramp_case(params, bank):
    """Measured: scheduled 0.16 % overshoot at 1 m/s; frozen at the seed's 2 m/s point 0.37 % (2.3x); frozen
    at 1 m/s the fins are 12 % busier at 2.5 m/s. The heave velocity's feedback leaves less to the schedule
    than the three measurements did (0.47 against 1.04 %, 2.2x, and 78 % busier fins), the first bank
    less still (1.12 against 3.60 %)."""
    scheduled = _ramp_case(params, bank)
    at_2 = _ramp_case(params, _frozen(bank, 2.0))
    at_1 = _ramp_case(params, _frozen(bank, 1.0))
    assert scheduled["final_error_m"] < 0.05
    assert scheduled["overshoot_slow_pct"] <= 2.0
    soft = at_2["overshoot_slow_pct"]  # too soft where the fins are weak
    assert soft >= max(1.8 * scheduled["overshoot_slow_pct"], scheduled["overshoot_slow_pct"] + 0.15)
    assert at_1["fin_rms_fast_rad"] >= 1.08 * scheduled["fin_rms_fast_rad"]  # too busy where they are strong


def test_the_gains_change_across_the_speed_range(bank):
    """Each point is designed on its own with speed-dependent weights: measured 158 % (vertical) and
    79 % (heading) largest relative change of a gain entry between 1.0 and 2.5 m/s (1.5 % and 0.09 %
    with warm starts and constant weights)."""
    from infante_control.design.bank_design import gain_variation

    for name in ("vertical", "heading"):
        points = bank["loops"][name]["points"]
        assert gain_variation(points[0]["K"], points[-1]["K"]) > 0.3
        filters = [p["filter_rad_s"] for p in points]
        assert filters == sorted(filters) and filters[-1] > 2 * filters[0]  # actuation bandwidth grows with U


def test_no_neutral_mode_at_any_speed_of_the_grid(params, bank):
    """The sampled velocity-form loop (0.1 s) is strictly inside the unit circle every 0.05 m/s; with one
    integrator for two fins (the old structure) it has an eigenvalue at exactly 1."""
    import dataclasses

    from infante_control.design.analysis import discrete_closed_loop, spectral_radius

    family = PlantFamily(params)
    for spec in (VERTICAL, HEADING):
        points = bank["loops"][spec.name]["points"]
        radii = [spectral_radius(discrete_closed_loop(spec, points, family, float(u)))
                 for u in np.round(np.arange(1.0, 2.5001, 0.05), 6)]
        assert len(radii) == 31 and max(radii) < 0.9995, (spec.name, max(radii))  # measured 0.99639 / 0.99815
    # the check itself: the one-integrator structure (depth only) on the same gains minus the pitch
    # integrator's column has the neutral mode
    one = dataclasses.replace(VERTICAL, integrated=(2,))
    points = [dict(p, K=np.delete(np.array(p["K"]), 4, axis=1).tolist()) for p in bank["loops"]["vertical"]["points"]]
    eig = np.abs(np.linalg.eigvals(discrete_closed_loop(one, points, family, 2.0)))
    assert np.min(np.abs(eig - 1.0)) < 1e-9


def _pitch_and_depth_back(o, after_s, pitch_tol=0.005, depth_tol=0.1, depth=10.0):
    off = (np.abs(o["z"] - depth) > depth_tol) | (np.abs(o["theta"]) > pitch_tol)
    late = np.nonzero(off & (o["t"] >= after_s))[0]
    return (float(o["t"][late[-1]]) if len(late) else after_s), bool(off[-1])


def test_an_initial_pitch_of_a_quarter_radian_is_flown_out(params, bank):
    """The goal: pitch back within 0.02 rad of trim and depth within 0.1 m in 10 s. Measured 9.25 s (11.5 s
    to 0.005 rad); with the seed's three measurements 14.1 s, the first bank of two integrators 49.1 s
    (its slowest mode 15-28 s). With one integrator 0.1 rad stayed at 0.063 rad for good, and from
    0.25 rad the bow saturated and the depth error stayed at 1.7-3.6 m."""
    from infante_sim.linearize import trimmed_state
    from infante_sim.model import IX

    state = list(trimmed_state(params, 2.0, 10.0, 0.0))
    state[IX["theta"]] = 0.25
    sim = Simulator(params, dt=0.01, initial_state=state)
    o = run(sim, GsAutopilot(params, bank), Guidance(DepthProfile("constant", depth_m=10.0), SpeedProfile(2.0),
                                                     None, 0.0), 120.0)["odometry"]
    back_at, off_at_end = _pitch_and_depth_back(o, 0.0, pitch_tol=0.02)
    assert not off_at_end and back_at <= 10.0, back_at
    settled_at, _ = _pitch_and_depth_back(o, 0.0)
    assert settled_at <= 15.0, settled_at


@pytest.mark.parametrize("which", ["bank", "three measurements"])
def test_a_pitch_at_low_speed_with_full_thrust_is_flown_out_with_a_saturated_bow(params, bank, which):
    """0.25 rad nose up at 1 m/s while the surge loop drives to 2 m/s: the bow sits on its stop for
    seconds. With the seed's three measurements and the fins clipped one by one, the stern alone then
    answered the depth error, its lift pitched the nose further up, and the vehicle left the water (-62 m,
    2 rad; measured). Scaled as one move, the fins keep the combination the design gave them: back within
    0.02 rad and 0.1 m in 13.2 s (three measurements; measured). (With the bank flown, clipping fin by fin
    loses the vehicle on the bow override instead: test_a_bow_override_of_two_and_a_half_seconds_is_flown_out.)"""
    from infante_sim.linearize import trimmed_state
    from infante_sim.model import IX

    if which != "bank":
        bank = load_bank(THREE_MEASUREMENT_BANK, params=params)
    state = list(trimmed_state(params, 1.0, 10.0, 0.0))
    state[IX["theta"]] = 0.25
    sim = Simulator(params, dt=0.01, initial_state=state)
    out = run(sim, GsAutopilot(params, bank, initial_speed=1.0),
              Guidance(DepthProfile("constant", depth_m=10.0), SpeedProfile(2.0, 2.0), None, 0.0), 60.0)
    o = out["odometry"]
    assert np.max(np.abs(out["command"]["bow"])) >= params.fin_limit - 1e-9  # the case is the saturated one
    assert np.max(o["theta"]) <= 0.25 + 1e-6 and np.min(o["z"]) > 8.5
    back_at, off_at_end = _pitch_and_depth_back(o, 0.0, pitch_tol=0.02)
    assert not off_at_end and back_at <= 20.0, back_at


def test_a_saturated_move_is_the_designed_move_scaled(bank):
    """When a fin would pass its stop, the whole increment is scaled (its direction kept), not each fin
    clipped on its own."""
    points = bank["loops"]["vertical"]["points"]
    n_meas = len(bank["loops"]["vertical"]["spec"]["measured"])

    def loop(limit):
        return VelocityFormLoop(points, n_meas, 2, None, 0.1, limit, 100.0, (5.0, 0.5), n_int=2)

    bounded, free = loop(0.05), loop(100.0)
    y0, y1 = np.zeros(n_meas), np.zeros(n_meas)
    y1[1], y1[2] = 0.3, 0.3  # a pitch and a pitch rate
    for lp in (bounded, free):
        lp.step(2.0, y0, (0.0, 0.0))
    u_bounded, sat = bounded.step(2.0, y1, (0.0, 0.0))
    u_free, _ = free.step(2.0, y1, (0.0, 0.0))
    assert sat and np.max(np.abs(u_free)) > 0.05 and np.max(np.abs(u_bounded)) == pytest.approx(0.05)
    ratio = u_bounded / u_free
    assert ratio[0] == pytest.approx(ratio[1], rel=1e-9) and 0.0 < ratio[0] < 1.0


def test_a_bow_override_of_two_and_a_half_seconds_is_flown_out(params, bank):
    """A foreign 0.3 rad on the bow plane for 2.5 s: pitch within 0.005 rad and depth within 0.1 m
    9.55 s after it ends (measured; 13.8 s with the seed's three measurements, 16.2 s with the first
    two-integrator bank; with this bank and the fins clipped one by one the vehicle left the water). With
    one integrator the vehicle sat at 3.3 m instead of 10 m at t = 150 s."""
    from infante_missions.closed_loop import FinUpset

    sim = Simulator(params, dt=0.01, initial_depth=10.0)
    o = run(sim, GsAutopilot(params, bank), Guidance(DepthProfile("constant", depth_m=10.0), SpeedProfile(2.0),
                                                     None, 0.0), 120.0, FinUpset("bow", 0.3, 30.0, 2.5))["odometry"]
    back_at, off_at_end = _pitch_and_depth_back(o, 32.5)
    assert not off_at_end and back_at - 32.5 <= 12.0, back_at


def test_simultaneous_input_disk_margin_with_the_fin_lag_at_every_grid_speed(params, bank):
    """alpha >= 0.5 (gain [0.6, 1.67], phase +/-28 deg on both fins at once) with the 0.1 s lag, every
    0.05 m/s, in continuous time; measured minimum 0.945 at 1.0 m/s (0.587 with the seed's three
    measurements; the first two-integrator bank 0.767, its slowest mode 27.6 s; 0.46-0.54 before). Loop
    at a time is larger still. The sampled figure, as flown, is in
    test_sampled_disk_margins_as_flown_at_every_grid_speed."""
    from infante_control.design.analysis import frozen_loop, margins

    family = PlantFamily(params)
    points = bank["loops"]["vertical"]["points"]
    worst = math.inf
    for u in np.round(np.arange(1.0, 2.5001, 0.05), 6):
        m = margins(frozen_loop(family, VERTICAL, points, float(u)))["input"]
        assert min(m["disk_margin_loop_at_a_time"]) >= m["disk_margin_simultaneous"] - 1e-6
        worst = min(worst, m["disk_margin_simultaneous"])
    assert worst >= 0.5, worst
    # the check catches a bad design: the 2 m/s gain with its pitch-rate column's sign flipped
    flip = np.ones(np.array(points[0]["K"]).shape[1])
    flip[2] = -1.0
    bad = [dict(p, K=(np.array(p["K"]) * flip).tolist()) for p in points]
    loop = frozen_loop(family, VERTICAL, bad, 2.0)
    from infante_control.design.analysis import closed_loop_poles

    assert np.max(closed_loop_poles(loop).real) > 0 or margins(loop)["input"]["disk_margin_simultaneous"] < 0.5


def test_the_simultaneous_disk_margin_is_python_controls_figure_in_fewer_slicot_calls(params, bank):
    """analysis.simultaneous_disk_margin visits the frequencies in decreasing singular value and stops when
    none left can raise mu; the figure is python-control's disk_margins (AB13MD at all 1500 frequencies) to
    1e-10, on the continuous and the sampled loops of both channels, and on random 3x3 sensitivities."""
    import control

    from infante_control.design import analysis

    family = PlantFamily(params, grid_step=None)
    vertical, heading = bank["loops"]["vertical"]["points"], bank["loops"]["heading"]["points"]
    for L in (analysis._loops(analysis.frozen_loop(family, VERTICAL, vertical, 1.0))["output"],
              analysis.sampled_loops(family, VERTICAL, vertical, 1.0)["input"],
              analysis.sampled_loops(family, HEADING, heading, 2.1)["output"]):
        omega = analysis.OMEGA if L.dt == 0 else analysis.OMEGA[analysis.OMEGA < math.pi / L.dt]
        _, S, _ = analysis._sensitivities(L, omega)
        expected = control.disk_margins(L, omega, skew=0.0)[0]
        assert analysis.simultaneous_disk_margin(S) == pytest.approx(expected, rel=1e-10)
    # the search stops only when no frequency left can raise mu: 200 random 3x3 matrices scaled so that
    # every one has the same balanced bound (1), so any early stop misses the largest mu
    import slycot

    rng = np.random.default_rng(3)
    M = rng.normal(size=(200, 3, 3)) + 1j * rng.normal(size=(200, 3, 3))
    M /= analysis._balanced_norm(M)[:, None, None]
    mu = max(slycot.ab13md(m, np.ones(3, dtype=int), np.full(3, 2, dtype=int))[0] for m in M)
    assert analysis.simultaneous_disk_margin(M + 0.5 * np.eye(3)) == pytest.approx(1.0 / mu, rel=1e-10)
    # and the balanced bound is what makes it cheap: 31 AB13MD calls of 1500 on the vertical output loop
    calls = []
    counted = lambda *args: calls.append(1) or ab13md(*args)  # noqa: E731
    ab13md, slycot.ab13md = slycot.ab13md, counted
    try:
        loop = analysis._loops(analysis.frozen_loop(family, VERTICAL, vertical, 1.0))
        analysis.simultaneous_disk_margin(analysis._sensitivities(loop["output"], analysis.OMEGA)[1])
    finally:
        slycot.ab13md = ab13md
    assert 0 < len(calls) <= 60, len(calls)


def test_lpv_certificate_for_time_varying_speed(params, bank):
    """A parameter-dependent Lyapunov function P0 + (U - 1.75) P1 certifies the continuous interpolated
    loop for |dU/dt| up to 11.9 m/s^2 (measured; 2.78 with the seed's three measurements); a bank whose
    1.5 m/s point destabilizes its loop gets no certificate. The loop as flown, sampled, is certified in
    test_the_sampled_loop_is_certified_for_every_rate_the_speed_filter_allows."""
    from infante_control.design import lpv

    family = PlantFamily(params, grid_step=None)  # the plant linearized at each fine-grid speed, not snapped
    # a ceiling of 4 m/s^2 and a 10 % bisection: the claim is >= 1 m/s^2 (the full bisection: review_design.py)
    result = lpv.rate_bound(family, VERTICAL, bank["loops"]["vertical"]["points"], rate_max=4.0, tolerance=0.1)
    assert result["certified"] and result["rate_bound_mps2"] >= 1.0 and result["fine_grid_worst_eigenvalue"] < 0
    bad = [dict(p, K=(-np.array(p["K"])).tolist()) if p["speed"] == 1.5 else p
           for p in bank["loops"]["vertical"]["points"]]
    assert lpv.rate_bound(family, VERTICAL, bad)["rate_bound_mps2"] == 0.0


@pytest.mark.parametrize("controller", ["gs", "mpc"])
def test_both_controllers_schedule_on_the_speed_through_the_water_in_a_current(params, bank, controller):
    """A 0.5 m/s head current: 2.0 m/s through the water is 1.5 m/s over ground. The fins' authority is
    the water's, so both schedules sit at 2.0 (the surge loop holds the water speed too)."""
    from infante_control.mpc.autopilot import MpcAutopilot, load_preset
    from infante_sim.simulator import CurrentConfig

    sim = Simulator(params, dt=0.01, initial_depth=10.0, current=CurrentConfig((-0.5, 0.0, 0.0)))
    autopilot = GsAutopilot(params, bank) if controller == "gs" else MpcAutopilot(params, load_preset("tuned"))
    out = run(sim, autopilot, Guidance(DepthProfile("constant", depth_m=10.0), SpeedProfile(2.0, 2.0), None, 0.0),
              30.0)
    assert out["odometry"]["u"][-1] == pytest.approx(1.5, abs=0.05)  # over ground
    assert autopilot.scheduled_speed == pytest.approx(2.0, abs=0.03)


# ---------------------------------------------------------------- the loop as flown (issue 27)
GRID = np.round(np.arange(1.0, 2.5001, 0.05), 6)


def test_the_slowest_vertical_mode_is_faster_than_five_seconds_at_every_speed(params, bank):
    """Every 0.05 m/s the frozen vertical loop's slowest mode has a time constant <= 5 s (the design's
    decay rate 0.3 1/s; measured at most 2.50 s, at 1.0 m/s; 4.63 s with the seed's three measurements and
    a decay rate of 0.2; it was 15.5-27.6 s). The check catches a
    slow design: the same gains with the integrators' columns at a fifth."""
    from infante_control.design.analysis import frozen_loop
    from infante_control.design.review import slowest_time_constant_s

    family = PlantFamily(params, grid_step=None)
    points = bank["loops"]["vertical"]["points"]
    taus = [slowest_time_constant_s(frozen_loop(family, VERTICAL, points, float(u))) for u in GRID]
    assert max(taus) <= 5.0, max(taus)
    weak = np.ones(np.array(points[0]["K"]).shape[1])
    weak[N_VERTICAL:N_VERTICAL + 2] = 0.2  # [K_y, K_i (2), K_f (2)]: the integrators' columns
    slow = [dict(p, K=(np.array(p["K"]) * weak).tolist()) for p in points]
    assert max(slowest_time_constant_s(frozen_loop(family, VERTICAL, slow, float(u))) for u in (1.0, 2.0)) > 5.0


def test_sampled_disk_margins_as_flown_at_every_grid_speed(params, bank):
    """The loop as the node flies it (0.1 s, ZOH, its own controller matrices, the 0.1 s fin lag):
    simultaneous input disk margin >= 0.5 every 0.05 m/s, both loops. The sampled figure is the lower
    one (the hold's half-sample delay): at 2.1 m/s the heading loop has 0.80 sampled against 0.95 in
    continuous time (the first bank: 0.77 against 0.93, as the issue measured). The check catches a loop
    with too little damping: the heading loop's yaw-rate gain at 0.3 (0.455)."""
    from infante_control.design.analysis import frozen_loop, margins, sampled_margins

    family = PlantFamily(params, grid_step=None)
    for spec in (VERTICAL, HEADING):
        points = bank["loops"][spec.name]["points"]
        worst = min(sampled_margins(family, spec, points, float(u))["input"]["disk_margin_simultaneous"]
                    for u in GRID)
        assert worst >= 0.5, (spec.name, worst)
    heading = bank["loops"]["heading"]["points"]
    sampled = sampled_margins(family, HEADING, heading, 2.1)["input"]["disk_margin_simultaneous"]
    continuous = margins(frozen_loop(family, HEADING, heading, 2.1))["input"]["disk_margin_simultaneous"]
    assert sampled < continuous - 0.05
    assert sampled == pytest.approx(0.80, abs=0.01)  # the figure above: a sampled loop built wrong moves it
    damped_less = [dict(p, K=(np.array(p["K"]) * np.array([1, 0.3, 1, 1])).tolist()) for p in heading]
    assert sampled_margins(family, HEADING, damped_less, 2.0)["input"]["disk_margin_simultaneous"] < 0.5


def test_the_sampled_loop_is_certified_for_every_rate_the_speed_filter_allows(params, bank):
    """A discrete-time parameter-dependent Lyapunov function V = x' (P0 + (U - 1.75) P1) x of the sampled
    loop as flown decreases at every sample while the scheduled speed changes by up to 0.075 m/s per
    sample (0.75 m/s^2): the most the 2 s speed filter lets it change, whatever the speed log reads (the
    measured speed is clipped to the bank's 1.0-2.5 m/s). LMIs on the 0.05 m/s grid; the certificate
    checked every 0.005 m/s with the plant linearized there."""
    from infante_control.design import lpv
    from infante_control.scheduled.autopilot import SPEED_FILTER_S

    family = PlantFamily(params, grid_step=None)
    required = lpv.scheduling_rate_limit_mps2((1.0, 2.5), SPEED_FILTER_S)
    assert required == pytest.approx(0.75)
    for spec in (VERTICAL, HEADING):
        points = bank["loops"][spec.name]["points"]
        grid = lpv.discrete_matrices(family, spec, points, GRID)
        fine = lpv.discrete_matrices(family, spec, points, np.round(np.arange(1.0, 2.5001, 0.005), 6))
        # solved for twice the rate (a solution at the edge of feasibility on the grid can fail between
        # its speeds: the vertical one solved at 0.75 m/s^2 did, by +0.13), checked at the rate claimed
        found = lpv.discrete_certificate(grid, fine, required, 1.75, headroom=(2.0, 4.0))
        assert found is not None, spec.name
        P0, P1, _solved_at, _worst = found
        assert lpv.discrete_check(fine, P0, P1, required * 0.1, 1.75) < 0, spec.name
        if spec is VERTICAL:  # the check itself: the same certificate does not hold for the loop with its
            flip = np.ones(np.array(points[0]["K"]).shape[1])  # pitch-rate gains reversed
            flip[2] = -1.0
            bad = [dict(p, K=(np.array(p["K"]) * flip).tolist()) for p in points]
            bad_fine = lpv.discrete_matrices(family, VERTICAL, bad, GRID)
            assert lpv.discrete_check(bad_fine, P0, P1, required * 0.1, 1.75) > 0


def test_no_speed_triangle_breaks_the_vertical_loop_and_the_check_finds_one_that_breaks_the_seeds(params, bank):
    """The counter-example side. The scheduled speed swept over the whole range and back in 2-60 samples
    (up to 15 m/s^2, twenty times what the filter lets through): the vertical loop flown never grows
    (per-sample radius at most 0.984, at 2 samples; measured). The same search on the bank of the seed's
    three measurements finds its divergence: alternating 1.0 / 2.5 m/s every sample grows by 1.02 per
    sample (the first bank diverged at 5.0-7.5 m/s^2, which the README once called safe)."""
    from infante_control.design import lpv
    from infante_control.design.bank_design import VERTICAL_THREE_MEASUREMENTS

    family = PlantFamily(params, grid_step=None)
    points = bank["loops"]["vertical"]["points"]
    result = lpv.slowest_destabilizing_triangle(family, VERTICAL, points, periods=range(2, 61))
    assert result["slowest_unstable"] is None and max(result["radius_by_period"].values()) < 0.995
    seeds = load_bank(THREE_MEASUREMENT_BANK, params=params)["loops"]["vertical"]["points"]
    bad = lpv.slowest_destabilizing_triangle(family, VERTICAL_THREE_MEASUREMENTS, seeds,
                                             periods=range(2, 41))["slowest_unstable"]
    assert bad is not None and bad["rate_mps2"] > 0.75, bad
