"""The waves in the plant (issue 44): first-order loads on the hull, and the flow its hydrodynamics see.

Held to the analytical first-order solution for a slender cylinder in a regular head sea (Froude-Krylov
strip integral, its heave force in phase with the elevation over the centre and its pitch moment in
quadrature, the sinc of the hull's length in the wave), to the Morison limit of a long wave
(displaced plus added mass times the water's acceleration), to the e^(-kz) decay and to linearity in the
amplitude; and, free, to what a neutral hull in a long swell does: it moves with the water.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from infante_sim.compiled_model import wave_inputs as compiled_wave_inputs
from infante_sim.model import InfanteModel
from infante_sim.params import load_parameters
from infante_sim.simulator import Simulator
from infante_sim.wave_loads import WAVE_INPUT_NAMES, WaveLoads, hull_strips, wave_inputs
from infante_sim.waves import WaveField, sea_state

P = load_parameters()
RHO_G = 1025.0 * 9.81
IX = {name: i for i, name in enumerate(WAVE_INPUT_NAMES)}


def regular(amplitude: float = 1.0, period: float = 8.0, towards: float = math.pi, phase: float = 0.0) -> WaveField:
    """One deep-water component of ``amplitude`` [m] and ``period`` [s], going towards ``towards`` [rad]."""
    w = 2.0 * math.pi / period
    return WaveField(np.array([w]), np.array([w * w / 9.81]), np.array([amplitude]), np.array([towards]),
                     np.array([phase]))


def at(depth: float, heading: float = 0.0, north: float = 0.0) -> np.ndarray:
    state = np.zeros(16)
    state[0], state[2], state[5] = north, depth, heading
    return state


def cylinder(length: float = 4.5, strips: int = 64, mass_per_m: float = 500.0):
    """A uniform cylinder on the axis: stations (S, 3), strip masses (S,)."""
    edges = np.linspace(-length / 2, length / 2, strips + 1)
    stations = np.zeros((strips, 3))
    stations[:, 0] = 0.5 * (edges[:-1] + edges[1:])
    return stations, np.full(strips, mass_per_m * length / strips)


def froude_krylov(field, t, state, stations, masses):
    out = np.zeros(11)
    return wave_inputs(t, state, *_field(field), stations, masses, np.zeros(9), out)


def _field(field):
    from infante_sim.wave_loads import field_arrays

    return field_arrays(field)


def test_the_froude_krylov_heave_force_and_pitch_moment_of_a_cylinder_are_the_analytical_strip_integral():
    # head sea along the hull (waves going south, the hull heading north), a short wave so that the
    # hull's length matters: Z = -rho A L a w^2 e^(-kz) sinc(kl) cos(wt), M = 2 rho A a w^2 e^(-kz)
    # (sin(kl)/k^2 - l cos(kl)/k) sin(wt) with l = L/2 (the elevation over the centre is a cos(wt))
    period, depth, length, mass_per_m = 2.5, 4.0, 4.5, 500.0
    field = regular(0.7, period, towards=math.pi)
    w, k = field.w[0], field.k[0]
    stations, masses = cylinder(length, 400, mass_per_m)
    half = length / 2
    decay = math.exp(-k * depth)
    heave_amplitude = mass_per_m * length * 0.7 * w * w * decay * math.sin(k * half) / (k * half)
    lever = math.sin(k * half) / k ** 2 - half * math.cos(k * half) / k  # the integral of x sin(kx) over the hull, / 2
    pitch_amplitude = 2 * mass_per_m * 0.7 * w * w * decay * lever
    for t in np.linspace(0.0, period, 13):
        loads = froude_krylov(field, t, at(depth), stations, masses)
        assert field.elevation(t) == pytest.approx(0.7 * math.cos(w * t), abs=1e-12)
        assert loads[IX["load_z"]] == pytest.approx(-heave_amplitude * math.cos(w * t), abs=1e-4 * heave_amplitude)
        # waves going south meet the nose first: the moment leads the heave force by a quarter period
        assert loads[IX["load_m"]] == pytest.approx(-pitch_amplitude * math.sin(w * t), abs=1e-4 * pitch_amplitude)
        assert loads[IX["load_y"]] == pytest.approx(0.0, abs=1e-9)  # head sea: nothing sideways
        assert loads[IX["load_n"]] == pytest.approx(0.0, abs=1e-9)
    assert math.sin(k * half) / (k * half) < 0.8  # the hull's length in the wave is what was tested


def test_the_loads_decay_as_exp_minus_kz_and_scale_with_the_amplitude():
    loads = WaveLoads(regular(1.0, 6.0), P)
    k = loads.field[1, 0]
    times = np.linspace(0.0, 6.0, 25)
    for name in ("load_x", "load_z", "load_m", "flow_u", "flow_w"):
        peak = {z: max(abs(loads.inputs(t, at(z))[IX[name]]) for t in times) for z in (5.0, 15.0)}
        assert peak[15.0] / peak[5.0] == pytest.approx(math.exp(-k * 10.0), rel=1e-3), name
    double = WaveLoads(regular(2.0, 6.0), P)
    for t in times:
        assert double.inputs(t, at(7.0)) == pytest.approx(2.0 * loads.inputs(t, at(7.0)), rel=1e-12, abs=1e-12)
    deep = WaveLoads(regular(1.0, 6.0), P).inputs(1.3, at(300.0))
    assert np.max(np.abs(deep)) < 1e-10  # far below, nothing


def test_a_long_wave_gives_the_morison_load_displaced_plus_added_mass_times_the_water_acceleration():
    field = regular(1.0, 60.0, towards=math.pi)
    loads = WaveLoads(field, P)
    for t in (0.0, 7.0, 21.0):
        kin = field.kinematics(t, 0.0, 0.0, 10.0)
        a_down, a_north = kin["acceleration_ned"][2], kin["acceleration_ned"][0]
        got = loads.inputs(t, at(10.0))
        assert got[IX["load_z"]] == pytest.approx((P.mass - P.Z_wdot) * a_down, rel=2e-3, abs=1e-3)
        assert got[IX["load_x"]] == pytest.approx((P.mass - P.X_udot) * a_north, rel=2e-3, abs=1e-3)
        # diffraction through M_wdot, and the surge Froude-Krylov force at the centre of buoyancy, above the CG
        assert got[IX["load_m"]] == pytest.approx(-P.M_wdot * a_down - P.bg_distance * P.mass * a_north,
                                                  rel=0.01, abs=0.05)
        assert got[IX["flow_w"]] == pytest.approx(kin["velocity_ned"][2], rel=1e-3, abs=1e-6)


def test_a_beam_sea_pushes_sideways_and_a_turned_hull_sees_the_sea_turned():
    field = regular(1.0, 7.0, towards=math.pi / 2)  # going east; the hull heads north
    loads = WaveLoads(field, P)
    head_on = WaveLoads(regular(1.0, 7.0, towards=math.pi), P)
    for t in np.linspace(0.0, 7.0, 8):
        beam = loads.inputs(t, at(5.0))
        a_down = field.kinematics(t, 0.0, 0.0, 5.0 - P.bg_distance)["acceleration_ned"][2]  # on the axis
        # every strip in the same phase: no surge, and a pitch moment only through the seed's M_wdot
        assert abs(beam[IX["load_x"]]) < 1e-6
        assert beam[IX["load_m"]] == pytest.approx(-P.M_wdot * a_down, rel=1e-9, abs=1e-9)
        # the sea going east, met by a hull heading west, is a head sea
        assert loads.inputs(t, at(5.0, heading=-math.pi / 2)) == pytest.approx(
            head_on.inputs(t, at(5.0)), rel=1e-9, abs=1e-6)
    assert max(abs(loads.inputs(t, at(5.0))[IX["load_y"]]) for t in np.linspace(0, 7, 15)) > 1000.0


def test_the_compiled_wave_inputs_are_the_python_ones_and_the_plants_agree_in_a_sea():
    sea = WaveField.realise(sea_state("ss5", seed=4, spreading_s=2.0, directions=5, components=20))
    loads = WaveLoads(sea, P)
    rng = np.random.default_rng(1)
    for _ in range(20):
        state = np.concatenate([rng.normal(0, 20, 2), [rng.uniform(0, 20)], rng.normal(0, 0.3, 3),
                                rng.normal(0, 1, 6), np.zeros(4)])
        t = rng.uniform(0, 500)
        python = loads.inputs(t, state)
        compiled = compiled_wave_inputs(t, state, loads.field, loads.water_depth, loads.stations,
                                        loads.strip_mass, loads.added, np.zeros(11))
        assert compiled == pytest.approx(python, rel=1e-12, abs=1e-9)
    a = Simulator(P, dt=0.02, initial_depth=5.0, waves=sea, plant="compiled")
    b = Simulator(P, dt=0.02, initial_depth=5.0, waves=sea, plant="python")
    for _ in range(200):
        a.step()
        b.step()
    assert a.state == pytest.approx(b.state, rel=1e-9, abs=1e-9)
    c = Simulator(P, dt=0.02, initial_depth=5.0, waves=sea, plant="compiled")
    states, _ = c.advance(200)  # the compiled loop takes the waves as the step does
    assert states[-1].tolist() == pytest.approx(a.state, rel=1e-12, abs=1e-12)
    assert abs(a.state[2] - 5.0) > 0.05  # and the sea did move it


def test_a_neutral_hull_in_a_long_swell_moves_with_the_water():
    # no thrust, fins centred, at 30 m in a 40 s swell: its heave and surge velocity are the water's
    field = regular(1.0, 40.0, towards=0.0)
    w, k = field.w[0], field.k[0]
    orbital = w * math.exp(-k * 30.0)
    state = [0.0, 0.0, 30.0] + [0.0] * 13
    state[6] = orbital  # moving with the water from the start (the crest is over it)
    sim = Simulator(P, dt=0.02, initial_state=state, waves=field)
    times, heave, surge = [], [], []
    for _ in range(2000):
        sim.step()
        times.append(sim.time)
        surge.append(sim.state[6])
        heave.append(sim.state[8])
    t = np.array(times)
    basis = np.column_stack([np.cos(w * t), np.sin(w * t), np.ones_like(t)])
    cu = np.linalg.lstsq(basis, np.array(surge), rcond=None)[0]
    cw = np.linalg.lstsq(basis, np.array(heave), rcond=None)[0]
    assert math.hypot(cu[0], cu[1]) == pytest.approx(orbital, rel=0.01)
    assert math.hypot(cw[0], cw[1]) == pytest.approx(orbital, rel=0.01)
    assert cw[1] == pytest.approx(-orbital, rel=0.02)  # down velocity -a w e sin(wt): rising after the crest


def test_without_the_waves_inputs_the_model_is_the_flat_sea_model_to_the_last_bit():
    model = InfanteModel(P)
    state = [1.0, 2.0, 5.0, 0.05, 0.1, 0.2, 2.0, 0.1, 0.05, 0.01, 0.02, 0.03, 0.1, -0.1, 0.05, 300.0]
    flat = model.derivatives(state, [0.1, -0.1, 0.05, 300.0])
    assert model.derivatives(state, [0.1, -0.1, 0.05, 300.0], wave=(0.0,) * 11) == flat
    pushed = model.derivatives(state, [0.1, -0.1, 0.05, 300.0], wave=(0.0,) * 7 + (1000.0, 0.0, 0.0, 0.0))
    assert pushed[8] > flat[8]  # a downward wave load accelerates the hull down


def test_the_strips_carry_the_displaced_mass_centred_on_the_centre_of_gravity():
    stations, masses = hull_strips(P)
    assert masses.sum() == pytest.approx(P.buoyancy / P.gravity, rel=1e-12)
    assert float(np.sum(masses * stations[:, 0])) == pytest.approx(0.0, abs=1e-9)
    assert np.all(stations[:, 2] == -P.bg_distance)
