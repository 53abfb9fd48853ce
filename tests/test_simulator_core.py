"""The simulator core: command hygiene, safe command, current, noise, divergence."""

from __future__ import annotations

import math

import pytest

from infante_sim.model import IX
from infante_sim.params import load_parameters
from infante_sim.simulator import SAFE_COMMAND, CurrentConfig, NoiseConfig, SimulationDiverged, Simulator


@pytest.fixture
def sim():
    return Simulator(load_parameters(), dt=0.01, initial_depth=10.0)


@pytest.mark.parametrize("bad", [(math.nan, 0, 0, 0), (0, math.inf, 0, 0), (0, 0, 0), ("a", 0, 0, 0), None])
def test_malformed_commands_are_rejected_and_the_last_valid_one_held(sim, bad):
    sim.apply_command((0.1, 0.05, 0.0, 150.0))
    check = sim.apply_command(bad)
    assert not check.accepted and check.reason
    assert sim.rejected_commands == 1
    assert sim.command == (0.1, 0.05, 0.0, 150.0)


def test_commands_beyond_limits_are_saturated_and_flagged(sim):
    check = sim.apply_command((1.0, -1.0, 0.0, 1e6))
    assert check.accepted and check.saturated == (True, True, False, True)
    lim = sim.params.fin_limit
    assert sim.command == (lim, -lim, 0.0, sim.params.thrust_max)


def test_safe_command_after_a_silent_controller():
    sim = Simulator(load_parameters(), dt=0.01, initial_depth=10.0, command_timeout=0.5)
    sim.apply_command((0, 0, 0, 141.6))
    for _ in range(60):
        sim.step()
    assert sim.in_safe_mode
    for _ in range(500):
        sim.step()
    assert sim.state[IX["delta_b"]] == pytest.approx(SAFE_COMMAND[0], abs=1e-3)
    assert sim.state[IX["thrust"]] < 20.0
    sim.apply_command((0, 0, 0, 141.6))
    assert not sim.in_safe_mode


def test_constant_current_drifts_the_vehicle_and_shows_in_ground_velocity():
    sim = Simulator(load_parameters(), dt=0.05, initial_depth=10.0, current=CurrentConfig((0.0, 0.3, 0.0)))
    sim.apply_command(sim.command)
    for _ in range(200):
        sim.step()
    assert sim.state[IX["y"]] == pytest.approx(0.3 * 10.0, rel=1e-3)
    assert sim.measure().nu_ground[1] == pytest.approx(0.3, abs=1e-3)  # heading north: east = starboard


def test_gauss_markov_current_and_noise_are_seeded_and_repeatable():
    def run(seed):
        s = Simulator(load_parameters(), dt=0.1, initial_depth=10.0, seed=seed,
                      current=CurrentConfig((0.1, 0.0, 0.0), 0.05, 20.0), noise=NoiseConfig(depth_m=0.1))
        for _ in range(100):
            s.step()
        return s.current_ned, s.measure().depth

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_non_finite_state_stops_the_simulator():
    sim = Simulator(load_parameters(), dt=0.01, initial_depth=10.0)
    sim.state[IX["w"]] = math.nan
    with pytest.raises(SimulationDiverged, match="non-finite"):
        sim.step()


@pytest.mark.parametrize("kwargs, field", [({"dt": 0.0}, "dt"), ({"substeps": 0}, "substeps"),
                                           ({"initial_depth": -1.0}, "depth"),
                                           ({"command_timeout": -1.0}, "command_timeout")])
def test_bad_configuration_is_refused_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Simulator(load_parameters(), **kwargs)
