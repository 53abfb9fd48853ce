"""MPC core and autopilot on the nonlinear plant (pure core, no ROS)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from infante_core.samples import OdometrySample

from infante_control.common.autopilot import MeasurementError
from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
from infante_control.mpc.autopilot import MpcAutopilot, load_preset
from infante_control.mpc.linear_mpc import LinearMpc, MpcSettings, PlantModel
from infante_missions.closed_loop import run
from infante_sim.params import load_parameters
from infante_sim.simulator import CurrentConfig, Simulator


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def pulse_run(params, preset, duration=110.0, plant=None, current=(0.0, 0.0, 0.0)):
    sim = Simulator(plant or params, dt=0.01, initial_depth=10.0, current=CurrentConfig(current))
    guidance = Guidance(DepthProfile("pulse", depth_m=10.0, amplitude_m=8.0, start_s=10.0, period_s=100.0),
                        SpeedProfile(2.0), None, 0.0)
    return run(sim, MpcAutopilot(params, preset), guidance, duration)


def test_tuned_preset_meets_the_pulse_goals_on_the_nonlinear_plant(params):
    """The seed's case (8 m pulse at t = 10 s, period 100 s, 2 m/s): down at 10 s, up at 60 s."""
    out = pulse_run(params, load_preset("tuned"))
    m = out["metrics"]
    assert m["depth_steps"] == 2
    assert m["depth_overshoot_pct"] <= 1.0
    assert m["settling_time_s"] <= 25.0
    assert m["steady_state_error_m"] < 0.05
    assert m["pitch_max_abs_rad"] <= 0.2
    assert m["max_slack"] <= 0.01
    # the fins stay well off their stops (the plant clips at the limit, so "within the limit" would
    # prove nothing): measured bow peak 0.21 rad of 0.44, never in saturation
    assert np.max(np.abs(out["command"]["bow"])) <= 0.25 and np.max(np.abs(out["command"]["stern"])) <= 0.25
    assert m["bow_saturation_time_s"] == 0.0 and m["stern_saturation_time_s"] == 0.0
    assert m["fallback_steps"] == 0 and np.all(np.isfinite(out["command"]["bow"]))


def test_seed_preset_runs_safely_whatever_its_performance(params):
    """Reproduce the paper's preset; its figures are reported, only safety is asserted here."""
    out = pulse_run(params, load_preset("seed"), duration=40.0)
    for fin in ("bow", "stern", "rudder"):
        assert np.all(np.isfinite(out["command"][fin]))
        assert np.max(np.abs(out["command"][fin])) <= params.fin_limit + 1e-9
    assert out["metrics"]["depth_error_max_m"] < 20.0


def test_offset_free_with_model_error_and_current(params):
    """Plant 2% heavy with 20% weaker stern planes and a 0.3 m/s cross current; model nominal."""
    plant = params.replace(buoyancy_ratio=0.99, Z_ds=params.Z_ds * 0.8, M_ds=params.M_ds * 0.8)
    out = pulse_run(params, load_preset("tuned"), duration=60.0, plant=plant, current=(0.0, 0.3, 0.0))
    o = out["odometry"]
    late = o["t"] > 50.0
    assert np.max(np.abs(o["z"][late] - 18.0)) < 0.05


def test_unsolved_qps_escalate_shifted_plan_then_cold_start_then_safe(params):
    """A QP that is not solved: the shifted plan (control horizon - 1 steps), then a cold start from
    the measurement at every step (the input held, at most COLD_START_STEPS), then the safe
    command; the status says which and why; never a NaN."""
    from infante_control.mpc.linear_mpc import COLD_START_STEPS
    from infante_sim.simulator import SAFE_COMMAND

    ap = MpcAutopilot(params, load_preset("tuned"))
    meas = OdometrySample(0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    sp = Guidance(DepthProfile("constant", depth_m=12.0), SpeedProfile(2.0)).update(0.0, 0.0, 0.0)
    assert ap.step(meas, sp).mode == "tracking"
    solve = ap.vertical.solver.solve

    def unsolved(*args):  # from now on no solution counts as solved
        return solve(*args)._replace(solved=False, status="broken on purpose")

    ap.vertical.solver.solve = unsolved
    hu, cold = ap.preset.vertical.control_horizon, COLD_START_STEPS
    n = hu - 1 + cold + 2
    cmds = [ap.step(dataclasses.replace(meas, time=0.1 * (k + 1)), sp) for k in range(n)]
    for cmd in cmds:
        assert all(math.isfinite(v) for v in (cmd.bow, cmd.stern, cmd.rudder, cmd.thrust))
        assert abs(cmd.bow) <= params.fin_limit and abs(cmd.stern) <= params.fin_limit
    assert [c.mode for c in cmds] == ["hold_plan"] * (hu - 1) + ["reinitialized"] * cold + ["safe"] * 2
    assert "shifted plan" in cmds[0].fault_reason and "cold start" in cmds[hu].solver_status
    held = cmds[hu - 1]
    assert all((c.bow, c.stern) == (held.bow, held.stern) for c in cmds[hu - 1:hu - 1 + cold])  # input held
    assert "cold start" in cmds[-1].fault_reason
    assert (cmds[-1].bow, cmds[-1].stern, cmds[-1].thrust) == (SAFE_COMMAND[0], SAFE_COMMAND[1], SAFE_COMMAND[3])
    ap.vertical.solver.solve = solve  # the solver works again: a cold start, then tracking
    assert ap.step(dataclasses.replace(meas, time=0.1 * (n + 1)), sp).mode == "tracking"

def test_bad_measurement_is_refused_naming_the_field(params):
    ap = MpcAutopilot(params, load_preset("tuned"))
    sp = Guidance(DepthProfile(), SpeedProfile()).update(0.0, 0.0, 0.0)
    meas = OdometrySample(*[0.0] * 11, q=math.nan, r=0.0)
    with pytest.raises(MeasurementError, match="'q'"):
        ap.step(meas, sp)


def test_model_follows_the_speed(params):
    ap = MpcAutopilot(params, load_preset("tuned"), initial_speed=2.0)
    a_before = ap.vertical.Ad.copy()
    meas = OdometrySample(0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    sp = Guidance(DepthProfile("constant", depth_m=10.0), SpeedProfile(1.5)).update(0.0, 0.0, 0.0)
    ap.step(meas, sp)
    assert ap.scheduled_speed == pytest.approx(1.5)
    assert not np.allclose(ap.vertical.Ad, a_before)


def test_unknown_preset_and_bad_fields_are_named(tmp_path):
    with pytest.raises(ValueError, match="'fast'"):
        load_preset("fast")
    bad = tmp_path / "p.yaml"
    bad.write_text("x:\n  vertical: {sample_time_s: -1, prediction_horizon: 5, control_horizon: 2,"
                   " output_weights: [1,1,1], input_weights: [0,0], input_rate_weights: [1,1], soft_limits: [1,1]}\n"
                   "  heading: {}\n")
    with pytest.raises(ValueError, match="sample_time_s"):
        load_preset("x", bad)


def test_linear_mpc_respects_rate_and_input_bounds_on_a_double_integrator():
    model = PlantModel(A=np.array([[0.0, 1.0], [0.0, 0.0]]), B=np.array([[0.0], [1.0]]), B_d=np.array([[0.0], [1.0]]),
                       C_meas=np.eye(2), C_y=np.array([[1.0, 0.0]]), C_soft=np.array([[0.0, 1.0]]),
                       u_min=np.array([-1.0]), u_max=np.array([1.0]), du_max=np.array([0.2]))
    mpc = LinearMpc(model, MpcSettings(0.1, 20, 3, (1.0,), (0.0,), (0.1,), (0.5,)))
    x = np.zeros(2)
    us = []
    for _ in range(300):
        r = mpc.step(x, np.array([5.0]))
        us.append(r.u[0])
        x = mpc.Ad @ x + mpc.Bd[:, 0] * r.u[0]
    assert abs(x[0] - 5.0) < 0.05
    assert max(abs(u) for u in us) <= 1.0 + 1e-9
    assert max(abs(b - a) for a, b in zip([0.0] + us, us)) <= 0.2 + 1e-9


def _vertical_settings(preset, **changes):
    return dataclasses.replace(preset.vertical, **changes)


def _dive_sequence(mpc, steps=60, depth=10.0):
    """Closed loop of the linear model from rest at ``depth`` toward ``depth + 4`` m."""
    x = np.array([0.0, 0.0, depth, 0.0])
    inputs = []
    for _ in range(steps):
        r = mpc.step(np.array([x[2], x[3], x[1]]), np.array([depth + 4.0, 0.0, 0.0]))
        inputs.append(r.u.copy())
        x = mpc.Ad @ x + mpc.Bd @ r.u
    return np.array(inputs)


def test_condensed_and_sparse_forms_give_the_same_inputs(params):
    """Same QP, two formulations: the applied fins agree to the solver tolerance."""
    ap = MpcAutopilot(params, load_preset("tuned"))
    model, tuned = ap.vertical.model, ap.preset.vertical
    tight = dict(solver_eps_abs=1e-6, solver_eps_rel=1e-6, max_iterations=20000)
    condensed = _dive_sequence(LinearMpc(model, _vertical_settings(ap.preset, qp_form="condensed", **tight)))
    sparse = _dive_sequence(LinearMpc(model, _vertical_settings(ap.preset, qp_form="sparse", **tight)))
    assert tuned.qp_form == "condensed"
    assert np.max(np.abs(condensed - sparse)) < 1e-3
    assert np.max(np.abs(condensed)) > 0.05  # the manoeuvre moves the fins


def test_daqp_flies_the_qp_osqp_solves_to_a_tight_tolerance(params):
    """The default solver of the condensed QP (DAQP, an exact active-set method, warm-started from
    the last working set) and OSQP at 1e-9 apply the same fins through a dive, and the pulse case's
    cold start and warm steps take few active-set iterations."""
    ap = MpcAutopilot(params, load_preset("tuned"))
    model = ap.vertical.model
    assert ap.vertical.settings.solver == "daqp" and ap.heading.settings.solver == "daqp"
    tight = dict(solver_eps_abs=1e-9, solver_eps_rel=1e-9, max_iterations=200000, qp_solver="osqp")
    daqp = _dive_sequence(LinearMpc(model, ap.preset.vertical))
    osqp = _dive_sequence(LinearMpc(model, _vertical_settings(ap.preset, **tight)))
    assert np.max(np.abs(daqp - osqp)) < 1e-5
    assert np.max(np.abs(daqp)) > 0.05
    loose = _dive_sequence(LinearMpc(model, _vertical_settings(ap.preset, qp_solver="osqp")))
    assert np.max(np.abs(loose - osqp)) > 10 * np.max(np.abs(daqp - osqp))  # OSQP at the preset's 1e-3 is rougher


def test_a_wrong_sized_measurement_is_named_not_read_past():
    model = PlantModel(A=np.array([[0.0, 1.0], [0.0, 0.0]]), B=np.array([[0.0], [1.0]]), B_d=np.array([[0.0], [1.0]]),
                       C_meas=np.eye(2), C_y=np.array([[1.0, 0.0]]), C_soft=np.array([[0.0, 1.0]]),
                       u_min=np.array([-1.0]), u_max=np.array([1.0]), du_max=np.array([0.2]))
    mpc = LinearMpc(model, MpcSettings(0.1, 20, 3, (1.0,), (0.0,), (0.1,), (0.5,)))
    with pytest.raises(ValueError, match="2, 1 and 1 entries.*\\(3,\\)"):
        mpc.step(np.zeros(3), np.array([5.0]))
    with pytest.raises(ValueError, match="reference_rate"):
        mpc.step(np.zeros(2), np.array([5.0]), np.zeros(4))


def test_a_solver_that_does_not_fit_the_form_is_named():
    base = dict(sample_time_s=0.1, prediction_horizon=5, control_horizon=2, output_weights=(1.0,),
                input_weights=(0.0,), input_rate_weights=(1.0,), soft_limits=(1.0,))
    with pytest.raises(ValueError, match="qp_solver.*'qpoases'"):
        MpcSettings(**base, qp_solver="qpoases")
    with pytest.raises(ValueError, match="condensed QP only.*'sparse'"):
        MpcSettings(**base, qp_solver="daqp", qp_form="sparse")
    assert MpcSettings(**base, qp_form="sparse").solver == "osqp"


def test_plan_does_not_depend_on_the_operating_depth(params):
    """Depth is an integrator: the QP is posed about the current estimate, so a dive from 10 m
    and the same dive from 400 m apply the same fins."""
    ap = MpcAutopilot(params, load_preset("tuned"))
    shallow = _dive_sequence(LinearMpc(ap.vertical.model, ap.preset.vertical), depth=10.0)
    deep = _dive_sequence(LinearMpc(ap.vertical.model, ap.preset.vertical), depth=400.0)
    assert np.max(np.abs(shallow - deep)) < 1e-6  # rounding; the solver tolerance is 1e-3


def test_cold_start_and_every_pulse_step_converge_in_few_iterations(params):
    """Solver effort, counted in iterations (deterministic, unlike times). DAQP, warm-started from
    the last working set: at most 4 active-set iterations for both loops together, cold start
    included, over the seed's pulse case (measured: 2 for 1082 of its 1101 steps, 4 at most).
    OSQP's ADMM with the scaled slack (2 625 iterations on the cold start unscaled): the cold start
    within 100 iterations and every warm step within 80. No fallback either way."""
    out = pulse_run(params, load_preset("tuned"))
    iterations = np.asarray(out["status"]["iterations"])  # both loops
    assert iterations.max() <= 4
    assert out["metrics"]["fallback_steps"] == 0
    preset = load_preset("tuned")
    admm = dataclasses.replace(preset, vertical=dataclasses.replace(preset.vertical, qp_solver="osqp"),
                               heading=dataclasses.replace(preset.heading, qp_solver="osqp"))
    out = pulse_run(params, admm)
    iterations = np.asarray(out["status"]["iterations"])
    assert iterations[0] <= 100
    assert iterations[1:].max() <= 80
    assert out["metrics"]["fallback_steps"] == 0


def test_model_update_in_place_matches_a_fresh_controller(params):
    """set_model writes the new speed's matrices into OSQP in place: same result as a new one."""
    preset = load_preset("tuned")
    ap = MpcAutopilot(params, preset, initial_speed=2.0)
    updated = ap.vertical
    updated.set_model(ap._vertical_model(1.5))
    fresh = LinearMpc(ap._vertical_model(1.5), preset.vertical)
    assert np.max(np.abs(_dive_sequence(updated, 30) - _dive_sequence(fresh, 30))) < 1e-6


def test_the_model_cache_gives_the_controller_it_would_compute(params):
    """set_model's matrices are shared per (model, settings) across instances: a cached rebuild flies as a computed one.

    A computed controller, then the same model from the cache (a new instance, and an update
    2.0 -> 1.5 -> 2.0 on another), each flies the linear dive identically; no run state
    (estimate, plan) passes through the cache.
    """
    import infante_control.mpc.linear_mpc as linear_mpc

    preset = load_preset("tuned")
    ap = MpcAutopilot(params, preset, initial_speed=2.0)
    model_2, model_15 = ap._vertical_model(2.0), ap._vertical_model(1.5)
    linear_mpc._PROBLEM_CACHE.clear()
    computed = _dive_sequence(LinearMpc(model_2, preset.vertical), 30)
    assert len(linear_mpc._PROBLEM_CACHE) == 1
    flown = LinearMpc(model_2, preset.vertical)
    _dive_sequence(flown, 10)  # a run state the next instance must not inherit
    from_cache = _dive_sequence(LinearMpc(model_2, preset.vertical), 30)
    np.testing.assert_array_equal(from_cache, computed)

    def dive_with_updates(before: int, cached: bool) -> np.ndarray:
        """``before`` steps, a speed change 2.0 -> 1.5 -> 2.0, 20 steps more; the last ones returned."""
        mpc = LinearMpc(model_2, preset.vertical)
        _dive_sequence(mpc, before)
        for model in (model_15, model_2):
            if not cached:
                linear_mpc._PROBLEM_CACHE.clear()
            mpc.set_model(model)
        return _dive_sequence(mpc, 20)

    dive_with_updates(10, cached=True)  # fills the cache from a controller in another state
    np.testing.assert_array_equal(dive_with_updates(4, cached=True), dive_with_updates(4, cached=False))

    # nothing but the model's matrices travels: not another instance's own attributes (a wrapper)
    wrapped = LinearMpc(model_2, preset.vertical)
    wrapped.step = lambda *a, **k: None
    wrapped.set_model(ap._vertical_model(1.75))  # computed on the wrapped instance, cached
    clean = LinearMpc(model_2, preset.vertical)
    clean.set_model(ap._vertical_model(1.75))  # from the cache
    assert "step" not in vars(clean) and clean.step(np.zeros(3), np.zeros(3)).u.shape == (2,)


def test_bad_qp_form_and_tolerance_are_named():
    base = dict(sample_time_s=0.1, prediction_horizon=5, control_horizon=2, output_weights=(1.0,),
                input_weights=(0.0,), input_rate_weights=(1.0,), soft_limits=(1.0,))
    with pytest.raises(ValueError, match="qp_form.*'dense'"):
        MpcSettings(**base, qp_form="dense")
    with pytest.raises(ValueError, match="solver_eps_abs"):
        MpcSettings(**base, solver_eps_abs=0.0)


def test_presets_depth_reference_block_is_checked(tmp_path, params):
    assert load_preset("tuned").reference is not None and load_preset("seed").reference is None
    assert MpcAutopilot(params, load_preset("seed")).depth_reference is None
    loop = ("{sample_time_s: 0.1, prediction_horizon: 5, control_horizon: 2, output_weights: [1,1,1],"
            " input_weights: [0,0], input_rate_weights: [1,1], soft_limits: [1,1]}")
    head = "{sample_time_s: 0.1, prediction_horizon: 5, control_horizon: 2, output_weights: [1,1]," \
           " input_weights: [0], input_rate_weights: [1], soft_limits: [1]}"
    for block, message in (("{max_rate: 1.0}", "unknown field.*max_rate"), ("[1, 2]", "must be a mapping"),
                           ("{max_accel_mps2: -0.1}", "max_accel_mps2")):
        path = tmp_path / "p.yaml"
        path.write_text(f"x:\n  vertical: {loop}\n  heading: {head}\n  reference: {block}\n")
        with pytest.raises(ValueError, match=message):
            load_preset("x", path)


def test_the_soft_pitch_bound_holds_on_a_raw_8m_step_of_the_auv(params):
    """Without the depth profile the tuned MPC rides its soft pitch bound (0.18 rad) on an 8 m step.

    Measured: max |pitch| 0.1835 rad, slack 0.0034 rad. With the slack's exact (linear) penalty
    set to 0 the same run pitches to 0.195 rad with slack 0.015: the bound is no longer enforced.
    """
    preset = load_preset("tuned")
    raw = dataclasses.replace(preset, reference=None)
    sim = Simulator(params, dt=0.01, initial_depth=10.0)
    guidance = Guidance(DepthProfile("step", depth_m=10.0, final_m=18.0, start_s=5.0), SpeedProfile(2.0))
    out = run(sim, MpcAutopilot(params, raw), guidance, 60.0)
    bound = raw.vertical.soft_limits[0]
    assert bound == 0.18
    assert np.max(np.abs(out["odometry"]["theta"])) <= bound + 0.006
    assert out["metrics"]["max_slack"] <= 0.008
    assert out["metrics"]["depth_overshoot_pct"] <= 1.0
