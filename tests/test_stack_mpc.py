"""End to end in one process: simulator, guidance, MPC and recorder in lockstep."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from infante_bag.bag_reader import load_series
from infante_missions.scenario import load_scenario
from infante_missions.stack import run_in_process
from infante_sim.params import load_parameters


@pytest.fixture
def domain(ros):
    return ros.domain_id  # a private domain; the harness context itself stays unused


def test_mpc_pulse_through_ros_reaches_the_depth_and_records_everything(domain, tmp_path):
    scenario = dataclasses.replace(load_scenario("seed_mpc_pulse"), duration_s=40.0)
    result = run_in_process(scenario, "mpc", tmp_path / "mpc", domain_id=domain)
    assert result.steps == 4000 and not result.diverged and result.missed_commands == 0
    # lossless: every published sample and every command is in the bag
    assert result.recorded["/infante/odometry"] == 4001
    assert result.recorded["/infante/actuator_command"] == 401
    assert result.recorded["/infante/controller_status"] == 401
    series = load_series(tmp_path / "mpc")
    o = series.odometry
    late = o["t"] >= 35.0
    assert np.max(np.abs(o["z"][late] - 18.0)) < 0.1  # the 8 m step at t = 10 s has settled
    assert np.max(np.abs(o["theta"])) <= 0.2
    lim = load_parameters().fin_limit
    for fin in ("bow", "stern", "rudder"):
        assert np.max(np.abs(series.command[fin])) <= lim + 1e-9
    modes = list(series.status["mode"])
    assert "safe" not in modes
    # OSQP reaches its iteration limit on a few steps right after a setpoint step; the shifted
    # previous plan is applied then (measured: about 8 per setpoint step)
    assert modes.count("hold_plan") <= 0.04 * len(modes)
