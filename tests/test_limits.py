"""Each limit holds where it is written, with nothing downstream to hide it.

The plant saturates and rate-limits its own fins (not only ``Simulator.apply_command``); each
controller keeps its own output within the fin limit and the MPC within the fin rate, checked
on the controller's output alone (no plant after it to clip). Each test first shows that the
demand drives the output to the limit, so a limit set wrong (a factor, a sign) fails it.
"""

from __future__ import annotations

import numpy as np
import pytest
from infante_core.samples import OdometrySample

from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile
from infante_control.mpc.autopilot import MpcAutopilot, load_preset
from infante_control.scheduled.autopilot import GsAutopilot
from infante_sim.linearize import trimmed_state
from infante_sim.model import IX, InfanteModel
from infante_sim.params import load_parameters

P = load_parameters()
LIM, RATE = P.fin_limit, P.fin_rate_limit


@pytest.mark.parametrize("fin", ["delta_b", "delta_s", "delta_r"])
def test_the_plant_saturates_and_rate_limits_its_own_fins(fin):
    """A fin 0.01 rad inside its limit, commanded far beyond it: it moves toward the limit, not the command."""
    model = InfanteModel(P)
    state = trimmed_state(P, 2.0, depth=20.0)
    state[IX[fin]] = LIM - 0.01
    i = IX[fin] - IX["delta_b"]
    command = [state[IX["delta_b"]], state[IX["delta_s"]], state[IX["delta_r"]], state[IX["thrust"]]]
    command[i] = 10.0 * LIM  # beyond the limit: the model itself clips it
    rate = model.derivatives(state, command)[IX[fin]]
    assert rate == pytest.approx(0.01 / P.fin_time_constant, rel=1e-12)  # towards the limit, lagged
    state[IX[fin]] = -LIM
    assert model.derivatives(state, command)[IX[fin]] == pytest.approx(RATE, rel=1e-12)  # far: rate-limited


def test_the_plant_saturates_its_own_thrust():
    model = InfanteModel(P)
    state = trimmed_state(P, 2.0, depth=20.0)
    command = [state[12], state[13], state[14], 10.0 * P.thrust_max]
    expected = (P.thrust_max - state[15]) / P.thrust_time_constant
    assert model.derivatives(state, command)[15] == pytest.approx(expected, rel=1e-12)


def _dive_demand(autopilot, steps: int = 200):
    """The autopilot's commands for an 8 m dive from a vehicle that does not move (no plant)."""
    guidance = Guidance(DepthProfile("pulse", depth_m=10.0, amplitude_m=8.0, start_s=0.0, period_s=1e4),
                        SpeedProfile(2.0), None, 0.0)
    out = []
    for k in range(steps):
        t = 0.1 * k
        meas = OdometrySample(t, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0)
        command = autopilot.step(meas, guidance.update(t, 0.0, 0.0, 0.0))
        out.append((command.bow, command.stern, command.rudder))
    return np.array(out)


def test_the_gain_scheduled_autopilot_keeps_its_own_fins_within_the_limit():
    fins = _dive_demand(GsAutopilot(P))
    assert np.max(np.abs(fins[:, :2])) == pytest.approx(LIM, abs=1e-9)  # the demand reaches the limit
    assert np.max(np.abs(fins)) <= LIM + 1e-12


def test_the_gain_scheduled_loops_keep_their_own_fin_rate():
    """The GS's own rate limit, on its loops' output alone (no plant after it): measurements that jump
    back and forth (a pitch and a pitch rate of +-0.3 rad(/s), a heading of +-1 rad) ask for moves far
    beyond the rate; the fins move as fast as they may, and never faster, from the command sent last."""
    gs = GsAutopilot(P)
    for loop, jump in ((gs.vertical, np.array([0.0, 0.3, 0.3, 0.0][:gs.vertical.n_meas])),
                       (gs.heading, np.array([1.0, 0.0]))):
        errors = (0.0, 0.0) if loop.n_int == 2 else 0.0
        out = [np.zeros(loop.m)]
        for k in range(40):
            out.append(loop.step(2.0, jump * (1 if k % 2 else -1), errors)[0])
        moves = np.abs(np.diff(np.array(out), axis=0))
        assert np.max(moves) == pytest.approx(RATE * 0.1, rel=1e-9)  # the demand reaches the rate
        assert np.max(moves) <= RATE * 0.1 * (1 + 1e-12)
        assert np.max(np.abs(out)) <= LIM + 1e-12


def test_the_mpc_keeps_its_own_fins_within_the_limit_and_the_rate():
    fins = _dive_demand(MpcAutopilot(P, load_preset("tuned")))
    moves = np.abs(np.diff(fins, axis=0))
    assert np.max(moves[:, :2]) == pytest.approx(RATE * 0.1, rel=1e-3)  # it moves as fast as it may
    assert np.max(moves) <= RATE * 0.1 * (1 + 1e-6)
    assert np.max(np.abs(fins)) <= LIM + 1e-12


def test_once_a_fin_saturates_the_gain_scheduled_integrators_stop():
    """A 3 m depth error and 0.1 rad of pitch error held: the integrators drive both fins (heave force)
    until the bow reaches its stop at 1.2 s; from then on nothing winds on: the move is scaled as one,
    so the stern stops where it was (0.4357 rad) and stays (clipped fin by fin, with the three-measurement
    bank the stern wound 0.40 rad further). The anti-windup cuts the integrators' push into the stop,
    so the rest of the loop still acts: from 15 s a pitch rate of 0.05 rad/s oscillates and the fins
    answer it (the stern's moves 0.0097 rad rms, measured; without the anti-windup the integrators' push
    scales every move to nothing: the fins do not move at all)."""
    loop = GsAutopilot(P).vertical
    outputs = []
    for k in range(300):
        q = 0.05 * np.sin(2 * np.pi * k / 20) if k >= 150 else 0.0
        u, _saturated = loop.step(2.0, np.array([3.0, 0.1, q, 0.0][:loop.n_meas]), (3.0, 0.1))
        outputs.append(np.array(u, dtype=float))
    outputs = np.array(outputs)
    at_stop = np.flatnonzero(np.abs(outputs[:150, 0]) >= LIM - 0.005)  # (it stops just inside the limit)
    assert len(at_stop) and at_stop[0] < 100  # the bow plane is driven onto its stop
    stern_after = outputs[at_stop[0] + 1:150, 1]
    assert np.ptp(stern_after) < 0.005  # the stern does not wind on
    assert np.max(np.abs(outputs[:150])) <= LIM + 1e-12
    assert np.std(np.diff(outputs[160:, 1])) > 0.005  # and the loop still answers the pitch rate


def test_the_surge_integrator_does_not_wind_up_while_the_thrust_is_saturated():
    """Full thrust for 60 s (the speed held 1 m/s below the command), then the vehicle 0.2 m/s fast:
    the thrust comes off its limit at once, not after the integral of a minute unwinds."""
    from infante_control.common.surge import SurgeController

    surge = SurgeController(P.X_uu, P.thrust_min, P.thrust_max, 0.1)
    for _ in range(600):
        thrust = surge.step(2.5, 1.5)
    assert thrust == P.thrust_max
    assert surge.step(2.5, 2.7) < P.thrust_max  # without the anti-windup: 600 N for 25 s more
