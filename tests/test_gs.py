"""Gain-scheduled H-infinity control: design certificates, bank, velocity form, nonlinear cases."""

from __future__ import annotations

import math
import warnings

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
    generalized_plant,
)
from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
from infante_control.scheduled.autopilot import GsAutopilot
from infante_control.scheduled.bank import BankError, load_bank
from infante_control.scheduled.velocity_form import VelocityFormLoop, original_matrices
from infante_missions.closed_loop import run
from infante_sim.params import load_parameters
from infante_sim.simulator import Simulator

warnings.filterwarnings("ignore", message="Solution may be inaccurate")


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
        gp = generalized_plant(VERTICAL, *family.vertical(point["speed"]))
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
        assert gam_riccati == pytest.approx(point["gamma_full_order"], rel=0.01)  # two routes agree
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
            gp = generalized_plant(spec, *(family.vertical(p["speed"]) if name == "vertical"
                                           else family.horizontal(p["speed"])))
            A, B, C, D = gp.closed_loop(np.array(p["K"]))
            assert np.max(np.linalg.eigvals(A).real) < -1e-3
            assert hinf.hinf_norm_hamiltonian(A, B, C, D) == pytest.approx(p["gamma_lmi"], rel=1e-3)
            assert p["gamma_full_order"] <= p["gamma_lmi"] * (1 + 1e-6)
        check = check_fine_grid(params, spec, loop["points"], step=0.05)
        assert check["all_stable"] and len(check["points"]) == 31
        # between the design points the interpolated controller is no worse than the worst point
        worst_point = max(p["gamma_lmi"] for p in loop["points"])
        assert check["worst_gamma"] <= worst_point * 1.005
        assert worst_point <= {"vertical": 0.33, "heading": 0.56}[name]  # measured 0.322 / 0.546


def test_bank_for_another_plant_is_refused_naming_both_hashes(params, tmp_path):
    other = params.replace(mass=params.mass * 1.05)
    with pytest.raises(BankError) as info:
        load_bank(params=other)
    assert other.hash() in str(info.value) and params.hash() in str(info.value)


def test_velocity_form_equals_the_point_design_at_frozen_speed(bank):
    """The linearization property: at a frozen speed, velocity form == the LTI point design."""
    point = bank["loops"]["vertical"]["points"][2]
    K, wf, ts = np.array(point["K"]), bank["loops"]["vertical"]["spec"]["filter_rad_s"], 0.01
    loop = VelocityFormLoop([point], 3, 2, wf, ts, u_limit=10.0, rate_limit=1e3, error_limit=1e3)
    A, B, C = original_matrices(K, 3, 2, wf)
    sysd = scipy.signal.cont2discrete((A, B, C, np.zeros((2, 4))), ts, method="zoh")
    t = np.arange(0, 20, ts)
    y = np.stack([0.01 * np.sin(0.7 * t), 0.002 * np.sin(1.3 * t + 0.3), 0.003 * np.cos(0.9 * t)], axis=1)
    e = 0.02 * np.sin(0.4 * t)
    x = np.zeros(3)
    u_ref = []
    for k in range(len(t)):  # inputs of the original realization: [y; e]
        u_ref.append(sysd[2] @ x)
        x = sysd[0] @ x + sysd[1] @ np.concatenate([y[k], [e[k]]])
    u_vel = []
    loop.y_prev = np.zeros(3)
    for k in range(len(t)):
        u_vel.append(loop.u)
        loop.step(point["speed"], y[k], e[k])
    err = np.max(np.abs(np.array(u_ref) - np.array(u_vel)))
    assert err < 0.02 * np.max(np.abs(u_ref))  # equal to discretization error (ZOH of y vs of y')


def test_no_transient_when_the_speed_changes_at_an_equilibrium(bank):
    """No trim values: at equilibrium (y' = 0, e = 0) a scheduling change leaves the fins alone."""
    v = bank["loops"]["vertical"]
    loop = VelocityFormLoop(v["points"], 3, 2, v["spec"]["filter_rad_s"], 0.1, 0.4363, 0.5236, 2.0)
    loop.reset(u0=np.array([0.05, -0.03]))
    y = np.array([0.0, 0.02, 0.0])
    loop.step(2.0, y, 0.0)
    for speed in np.linspace(2.0, 1.0, 50):
        u, _ = loop.step(float(speed), y, 0.0)
    np.testing.assert_allclose(u, [0.05, -0.03], atol=1e-12)


def gs_run(params, depth, speed, duration, init_speed=2.0, bank=None):
    sim = Simulator(params, dt=0.01, initial_depth=10.0, initial_speed=init_speed)
    return run(sim, GsAutopilot(params, bank), Guidance(depth, speed, None, 0.0), duration)["metrics"]


def test_seed_200m_dive(params):
    m = gs_run(params, DepthProfile("step", depth_m=10.0, final_m=210.0, start_s=10.0), SpeedProfile(2.0), 480.0)
    assert m["depth_overshoot_m"] <= 1.0
    assert m["steady_state_error_m"] < 0.1
    assert m["pitch_max_abs_rad"] <= 0.35


def test_8m_change_while_the_speed_ramps_from_1_to_2_5(params):
    m = gs_run(params, DepthProfile("step", depth_m=10.0, final_m=18.0, start_s=20.0),
               SpeedProfile(1.0, 2.5, 10.0, 60.0), 150.0, init_speed=1.0)
    assert m["depth_overshoot_pct"] <= 2.0
    assert m["steady_state_error_m"] < 0.1
    assert math.isfinite(m["settling_time_s"])


# ---------------------------------------------------------------- the schedule itself
def _vertical_gains(bank) -> dict[float, np.ndarray]:
    return {p["speed"]: np.array(p["K"]) for p in bank["loops"]["vertical"]["points"]}


def test_interpolated_gain_is_the_convex_combination_of_its_two_neighbours(bank):
    """Computed here: K(1.1) = 0.8 K(1.0) + 0.2 K(1.5); K(2.35) = 0.3 K(2.0) + 0.7 K(2.5); exact at the points."""
    from infante_control.scheduled.bank import interpolate_gain

    points = bank["loops"]["vertical"]["points"]
    K = _vertical_gains(bank)
    # a swapped weight shows only where neighbouring designs differ: in today's bank 1.0 and 1.5
    # do (1.5, 2.0 and 2.5 are one controller: the degenerate schedule of the gain-scheduling issue)
    assert np.max(np.abs(K[1.0] - K[1.5])) > 1e-3
    np.testing.assert_allclose(interpolate_gain(points, 1.1), 0.8 * K[1.0] + 0.2 * K[1.5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(interpolate_gain(points, 2.35), 0.3 * K[2.0] + 0.7 * K[2.5], rtol=0, atol=1e-12)
    for speed, gain in K.items():
        np.testing.assert_allclose(interpolate_gain(points, speed), gain, rtol=0, atol=1e-12)
    np.testing.assert_allclose(interpolate_gain(points, 0.7), K[1.0], rtol=0, atol=0)  # held beyond the ends
    np.testing.assert_allclose(interpolate_gain(points, 3.0), K[2.5], rtol=0, atol=0)


def test_the_loop_flies_the_gain_of_the_measured_speed(bank):
    """The discrete update at speed s is the ZOH (computed here) of the velocity form of K(s), not of K(2.0)."""
    import scipy.linalg

    from infante_control.scheduled.velocity_form import velocity_matrices

    v = bank["loops"]["vertical"]
    wf, ts = v["spec"]["filter_rad_s"], 0.1
    loop = VelocityFormLoop(v["points"], 3, 2, wf, ts, 0.4363, 0.5236, 2.0)
    K = _vertical_gains(bank)
    for speed, gain in ((1.0, K[1.0]), (1.3, 0.4 * K[1.0] + 0.6 * K[1.5]), (2.5, K[2.5])):
        A, B = velocity_matrices(gain, 3, 2, wf)
        big = np.zeros((A.shape[0] + B.shape[1],) * 2)
        big[:A.shape[0], :A.shape[0]], big[:A.shape[0], A.shape[0]:] = A, B
        e = scipy.linalg.expm(big * ts)[:A.shape[0]]
        np.testing.assert_allclose(loop.matrix(speed), e, rtol=0, atol=1e-10)
    assert np.max(np.abs(loop.matrix(1.0) - loop.matrix(2.0))) > 1e-6


def test_the_autopilot_schedules_on_the_measured_speed(params, bank):
    """Every step hands the vertical and heading loops the measured speed (clipped to the bank's range)."""
    from infante_ros.samples import OdometrySample

    ap = GsAutopilot(params, bank)
    seen = []
    for loop in (ap.vertical, ap.heading):
        inner = loop.step
        loop.step = lambda speed, y, e, inner=inner: (seen.append(speed), inner(speed, y, e))[1]
    sp = Guidance(DepthProfile("constant", depth_m=12.0), SpeedProfile(1.2)).update(0.0, 0.0, 0.0)
    for k, u in enumerate((1.2, 1.7, 0.8, 2.9)):
        ap.step(OdometrySample(0.1 * k, 0.0, 0.0, 10.0, 0.0, 0.01, 0.0, u, 0.0, 0.0, 0.0, 0.0, 0.0), sp)
    assert seen == [1.2, 1.2, 1.7, 1.7, 1.0, 1.0, 2.5, 2.5]
