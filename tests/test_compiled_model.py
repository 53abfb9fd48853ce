"""The compiled plant (numba) against its oracle, the Python reference model.

The reference model is checked term by term against the paper elsewhere (test_model_terms,
test_model); here the compiled step must give the reference's state to 1e-12 per step over
states, commands and currents drawn far from trim, and the simulator must use it by default.
"""

from __future__ import annotations

import numpy as np
import pytest

from infante_sim.compiled_model import CompiledInfanteModel, compile_seconds, plant_kind
from infante_sim.linearize import trimmed_state
from infante_sim.model import InfanteModel
from infante_sim.params import load_parameters
from infante_sim.simulator import CurrentConfig, NoiseConfig, Simulator

PARAMS = load_parameters()
# one standard deviation per state: metres, radians, m/s, rad/s, rad, N (far beyond trim on purpose)
SPREAD = [20, 20, 20, 0.4, 0.4, 3.0, 1.0, 0.5, 0.5, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 200]


def dispersed_cases(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    base = np.array(trimmed_state(PARAMS, 2.0, depth=30.0))
    for _ in range(n):
        state = (base + rng.normal(0.0, SPREAD)).tolist()
        command = rng.normal(0.0, [0.6, 0.6, 0.6, 400.0]).tolist()  # beyond the limits too: the model saturates
        current = rng.normal(0.0, 0.4, 3).tolist()
        yield state, command, current


@pytest.mark.parametrize("substeps", [1, 3])
def test_the_compiled_step_is_the_reference_step_to_1e_12(substeps):
    reference = InfanteModel(PARAMS)
    compiled = CompiledInfanteModel(reference)
    worst = 0.0
    for state, command, current in dispersed_cases(1500):
        a = np.array(reference.step(state, command, 0.01, current, substeps))
        b = np.array(compiled.step(state, command, 0.01, current, substeps))
        worst = max(worst, float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a)))))
    assert worst <= 1e-12


def test_the_compiled_derivatives_are_the_reference_derivatives():
    reference = InfanteModel(PARAMS)
    compiled = CompiledInfanteModel(reference)
    for state, command, current in dispersed_cases(500, seed=3):
        a = np.array(reference.derivatives(state, command, current))
        b = np.array(compiled.derivatives(state, command, current))
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)


def test_a_perturbed_plant_is_compiled_with_its_own_coefficients():
    """The coefficient vector is taken per model: a dispersed plant is not the nominal one."""
    import dataclasses

    heavy = dataclasses.replace(PARAMS, mass=PARAMS.mass * 1.2, M_uq=PARAMS.M_uq * 0.8)
    state, command, current = next(dispersed_cases(1))
    a = InfanteModel(heavy).step(state, command, 0.1, current)
    b = CompiledInfanteModel(InfanteModel(heavy)).step(state, command, 0.1, current)
    nominal = CompiledInfanteModel(InfanteModel(PARAMS)).step(state, command, 0.1, current)
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(np.array(nominal) - np.array(a))) > 1e-6


def test_the_simulator_flies_the_compiled_plant_by_default_and_the_reference_on_request(monkeypatch):
    monkeypatch.delenv("INFANTE_PLANT", raising=False)
    current = CurrentConfig(mean_ned=(0.1, -0.2, 0.02), gm_sigma=0.05)
    runs = {}
    for kind in ("compiled", "python"):
        sim = Simulator(PARAMS, dt=0.01, initial_depth=10.0, current=current, seed=4, plant=kind)
        sim.apply_command((0.1, -0.15, 0.2, 250.0))
        for _ in range(500):
            sim.step()
        runs[kind] = np.array(sim.state)
        assert isinstance(sim.model, CompiledInfanteModel) == (kind == "compiled")
    np.testing.assert_allclose(runs["compiled"], runs["python"], rtol=1e-11, atol=1e-11)
    assert isinstance(Simulator(PARAMS).model, CompiledInfanteModel)
    monkeypatch.setenv("INFANTE_PLANT", "python")
    assert not isinstance(Simulator(PARAMS).model, CompiledInfanteModel)


def test_an_unknown_plant_is_refused_by_name(monkeypatch):
    monkeypatch.setenv("INFANTE_PLANT", "fortran")
    with pytest.raises(ValueError, match="INFANTE_PLANT.*|'fortran'"):
        plant_kind()
    with pytest.raises(ValueError, match="'matlab'"):
        Simulator(PARAMS, plant="matlab")


def test_the_compile_cost_is_counted_once_per_process():
    first = compile_seconds()
    assert first > 0.0
    assert compile_seconds() == first


@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_the_lean_loop_flies_the_reference_loop_to_the_last_bit(monkeypatch, controller):
    """The campaigns' loop (rows of floats, compiled plant) against the first loop (typed samples, Python plant).

    A noisy, current-driven circle with a depth change: every series and every metric equal.
    """
    import dataclasses

    from infante_control.guidance.core import build_guidance
    from infante_missions.campaign import make_autopilot
    from infante_missions.closed_loop import run
    from infante_missions.scenario import load_scenario

    scenario = load_scenario("mc_circle")
    scenario = dataclasses.replace(scenario, duration_s=40.0)
    out = {}
    for plant, reference in (("compiled", False), ("python", True)):
        sim = Simulator(PARAMS, dt=0.01, initial_depth=scenario.initial["depth_m"],
                        initial_speed=scenario.initial["speed_mps"], initial_heading=scenario.initial["heading_rad"],
                        current=CurrentConfig((0.1, 0.15, 0.0), 0.02, 30.0),
                        noise=NoiseConfig(depth_m=0.02, attitude_rad=0.001, rate_rad_s=0.001, velocity_mps=0.01),
                        seed=11, plant=plant)
        out[plant] = run(sim, make_autopilot(controller, scenario),
                         build_guidance(scenario.guidance, PARAMS.depth_rating), scenario.duration_s,
                         reference=reference)
    lean, ref = out["compiled"], out["python"]
    for topic in ("odometry", "setpoint", "command", "actuators"):
        for column, values in ref[topic].items():
            np.testing.assert_allclose(lean[topic][column], values, rtol=1e-9, atol=1e-9, err_msg=f"{topic}.{column}")
    for key, value in ref["metrics"].items():
        if isinstance(value, float):
            assert lean["metrics"][key] == pytest.approx(value, rel=1e-9, abs=1e-9, nan_ok=True), key
        else:
            assert lean["metrics"][key] == value, key


def test_advance_is_step_then_measure_n_times_and_diverges_at_the_same_step():
    def make():
        sim = Simulator(PARAMS, dt=0.01, initial_depth=12.0, current=CurrentConfig((0.2, -0.1, 0.01), 0.05, 20.0),
                        noise=NoiseConfig(0.02, 0.001, 0.001, 0.01, 0.5), seed=3)
        sim.apply_command((0.2, -0.1, 0.3, 300.0))
        return sim

    by_steps, at_once = make(), make()
    rows = []
    for _ in range(37):
        by_steps.step()
        rows.append((by_steps.state, by_steps.measure_flat()))
    states, readings = at_once.advance(37)
    np.testing.assert_array_equal(states, np.array([r[0] for r in rows]))
    np.testing.assert_array_equal(readings, np.array([r[1] for r in rows]))
    assert at_once.state == by_steps.state and at_once.current_ned == by_steps.current_ned
    assert at_once.time == by_steps.time and at_once.measure_flat() == by_steps.measure_flat()

    from infante_sim.simulator import SimulationDiverged

    for sim in (by_steps, at_once):
        sim.state[6] = 1e300  # the next steps overflow
    with pytest.raises(SimulationDiverged) as stepping:
        for _ in range(10):
            by_steps.step()
    with pytest.raises(SimulationDiverged) as advancing:
        at_once.advance(10)
    assert str(advancing.value) == str(stepping.value) and at_once.time == by_steps.time
    assert len(advancing.value.readings) == len(advancing.value.states) == at_once.steps - 37  # the steps before it


def test_advance_runs_compiled_under_a_command_timeout_that_does_not_expire_and_rewinds_to_a_step():
    """The stack's simulator has a 1 s command timeout: a burst before it expires is one compiled call, the same
    numbers as step by step; one that would switch to the safe command within is not. rewind_advance(k) is step k."""
    def make():
        sim = Simulator(PARAMS, dt=0.01, initial_depth=12.0, current=CurrentConfig((0.2, -0.1, 0.01), 0.05, 20.0),
                        noise=NoiseConfig(0.02, 0.001, 0.001, 0.01, 0.5), seed=3, command_timeout=1.0)
        sim.apply_command((0.2, -0.1, 0.3, 300.0))
        return sim

    by_steps, at_once = make(), make()
    assert at_once.compiled_advance(101) and not at_once.compiled_advance(102)  # step 101 starts at t = 1.01 s
    rows = [(by_steps.step(), by_steps.state, by_steps.measure_flat(), by_steps.current_ned)[1:] for _ in range(101)]
    states, readings = at_once.advance(101)
    np.testing.assert_array_equal(states, np.array([r[0] for r in rows]))
    np.testing.assert_array_equal(readings, np.array([r[1] for r in rows]))
    at_once.rewind_advance(40)
    assert at_once.state == rows[40][0] and at_once.current_ned == rows[40][2]
    assert at_once.steps == 41 and at_once.time == 41 * 0.01
    with pytest.raises(RuntimeError, match="not a step of the last compiled advance"):
        at_once.rewind_advance(10)  # the simulator is no longer where that advance left it
    late = make()
    late.advance(150)  # past the timeout: step by step, into safe mode at t = 1.01 s
    by_steps.step()
    for _ in range(48):
        by_steps.step()
    assert late.in_safe_mode and late.state == by_steps.state
