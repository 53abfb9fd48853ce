"""The INFANTE plant core: parameters, linearization against the seed, integrator, turning circle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from infante_core.frames import wrap_angle
from scipy.integrate import solve_ivp

from infante_missions.metrics import fit_circle
from infante_sim.linearize import horizontal_plane, trim, trimmed_state, vertical_plane
from infante_sim.model import IX, InfanteModel
from infante_sim.params import ParameterError, load_parameters, parameters_from_document, provenance

SEED_A = np.array([[-1.4, 2.763, 0, 0.078], [2.108, -5.419, 0, -0.312], [1, 0, 0, -2], [0, 1, 0, 0]])
SEED_B = np.array([[-0.797, -0.201], [1.588, -0.809], [0, 0], [0, 0]])
SEED_EIGS = np.array([0.0, -6.51, -0.156 + 0.132j, -0.156 - 0.132j])


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def test_vertical_plane_at_2_mps_reproduces_the_seed_A_and_B(params):
    lm = vertical_plane(params, 2.0)
    assert lm.states == ("w", "q", "z", "theta") and lm.inputs == ("delta_b", "delta_s")
    assert np.max(np.abs(lm.A - SEED_A)) < 0.001  # as the README claims (measured 0.00097)
    assert np.max(np.abs(lm.B - SEED_B)) < 0.001


def test_vertical_plane_eigenvalues_match_the_seed_within_one_percent(params):
    eigs = vertical_plane(params, 2.0).eigenvalues()
    assert np.min(np.abs(eigs)) < 1e-9  # the pure depth integrator
    for target in SEED_EIGS[1:]:
        nearest = eigs[np.argmin(np.abs(eigs - target))]
        assert abs(nearest - target) <= 0.01 * abs(target)


def test_seed_derived_coefficients_follow_from_the_seed_A_and_B(params):
    """Re-derive m, I_y and the per-speed coefficients from the printed A, B and Table 2."""
    u0 = 2.0
    mass_matrix = np.array([[params.mass - params.Z_wdot, -params.Z_qdot],
                            [-params.M_wdot, params.inertia_y - params.M_qdot]])
    np.testing.assert_allclose(mass_matrix @ SEED_B[:2, 1], [params.Z_ds * u0**2, params.M_ds * u0**2], rtol=1e-4)
    forces = mass_matrix @ SEED_A[:2, :]
    np.testing.assert_allclose([forces[0, 0] / u0, forces[0, 1] / u0 - params.mass, forces[1, 0] / u0,
                                forces[1, 1] / u0], [params.Z_uw, params.Z_uq, params.M_uw, params.M_uq], rtol=1e-4)
    np.testing.assert_allclose(-forces[1, 3], params.bg_distance * params.weight, rtol=1e-3)
    np.testing.assert_allclose(mass_matrix @ SEED_B[:2, 0] / u0**2, [params.Z_db, params.M_db], rtol=1e-4)


def test_every_parameter_has_a_known_source_and_a_unit():
    for name, entry in provenance().items():
        assert entry["source"] in ("seed_table2", "seed_AB", "axisymmetry", "assumption"), name
        assert entry["unit"], name


def test_bad_parameter_files_are_refused_with_the_field_named():
    doc = {"parameters": {name: dict(entry) for name, entry in provenance().items()}}
    doc["parameters"]["mass"]["value"] = float("nan")
    with pytest.raises(ParameterError, match="'mass'"):
        parameters_from_document(doc)
    doc["parameters"]["mass"]["value"] = 2258.0
    del doc["parameters"]["X_uu"]
    with pytest.raises(ParameterError, match="X_uu"):
        parameters_from_document(doc)


def test_parameter_hash_is_stable_and_sensitive(params):
    assert params.hash() == load_parameters().hash()
    assert params.replace(M_uw=params.M_uw * 1.01).hash() != params.hash()


@pytest.mark.parametrize("speed", [1.0, 1.5, 2.5])
def test_linearization_scales_with_speed_as_the_coefficient_form_says(params, speed):
    """Hydrodynamic terms scale with u, fin terms with u^2, restoring terms not at all."""
    ref = vertical_plane(params, 2.0)
    lm = vertical_plane(params, speed)
    ratio = speed / 2.0
    np.testing.assert_allclose(lm.A[:2, :2], ref.A[:2, :2] * ratio, atol=1e-6)
    np.testing.assert_allclose(lm.A[:2, 3], ref.A[:2, 3], atol=1e-6)
    np.testing.assert_allclose(lm.B[:2], ref.B[:2] * ratio**2, atol=1e-6)
    assert lm.A[2, 3] == pytest.approx(-speed, abs=1e-6)


def test_trim_balances_drag_and_is_an_equilibrium(params):
    point = trim(params, 2.0)
    assert point.command[3] == pytest.approx(-params.X_uu * 4.0, rel=1e-6)
    d = InfanteModel(params).derivatives(point.state, point.command)
    assert max(abs(v) for i, v in enumerate(d) if i not in (IX["x"],)) < 1e-8
    assert d[IX["x"]] == pytest.approx(2.0)
    heavy = params.replace(buoyancy_ratio=0.99)
    heavy_trim = trim(heavy, 2.0)
    assert heavy_trim.state[IX["theta"]] != 0.0  # a heavy vehicle flies nose-up with stern plane


def test_rk4_matches_solve_ivp_on_a_manoeuvring_trajectory(params):
    model = InfanteModel(params)
    x0 = trimmed_state(model.params, 2.0, depth=20.0)
    command = [0.15, -0.1, 0.2, 200.0]
    dt, steps = 0.01, 3000
    x = x0
    for _ in range(steps):
        x = model.step(x, command, dt)
    ref = solve_ivp(lambda t, s: model.derivatives(s, command), (0, dt * steps), x0,
                    method="DOP853", rtol=1e-10, atol=1e-10)
    err = np.abs(np.array(x) - ref.y[:, -1])
    assert np.all(err[:12] < 1e-4), err
    assert abs(x[IX["z"]] - x0[IX["z"]]) > 1.0  # it did manoeuvre


def test_actuators_respect_deflection_and_rate_limits(params):
    model = InfanteModel(params)
    x = trimmed_state(model.params, 2.0)
    rates = []
    for _ in range(200):
        prev = x[IX["delta_s"]]
        x = model.step(x, [0, 5.0, 0, 141.6], 0.01)
        rates.append((x[IX["delta_s"]] - prev) / 0.01)
    assert x[IX["delta_s"]] <= params.fin_limit + 1e-9
    assert x[IX["delta_s"]] == pytest.approx(params.fin_limit, abs=1e-3)
    assert max(rates) <= params.fin_rate_limit + 1e-6


def _circle_fit(points):
    cx, cy, radius = fit_circle(points[:, 0], points[:, 1])
    return np.array([cx, cy]), radius


@pytest.mark.parametrize(("rudder", "diameter_m"), [(0.15, 113.1), (0.2, 85.4), (0.3, 57.8)])
def test_fixed_thrust_and_rudder_give_a_steady_turning_circle(params, rudder, diameter_m):
    """The seed's Fig. 7: after the transient, the circle's centre drifts < 1% of R per revolution."""
    model = InfanteModel(params)
    x = trimmed_state(model.params, 2.0, depth=30.0)
    command = [0.0, 0.0, rudder, x[IX["thrust"]]]
    dt = 0.02
    track = []
    for _ in range(int(600 / dt)):
        x = model.step(x, command, dt)
        track.append((x[IX["x"]], x[IX["y"]], x[IX["r"]]))
    track = np.array(track)
    r_ss = abs(track[-1, 2])
    period = 2 * math.pi / r_ss
    n_rev = int(period / dt)
    late = track[-2 * n_rev:]
    centre1, radius1 = _circle_fit(late[:n_rev, :2])
    centre2, radius2 = _circle_fit(late[n_rev:, :2])
    assert np.linalg.norm(centre2 - centre1) < 0.01 * radius2
    assert abs(radius2 - radius1) < 0.01 * radius2
    assert track[-1, 2] < 0  # positive rudder turns the nose to port
    # the README's figures (85 m at 0.2 rad, 58 m at 0.3 rad); they follow from the assumed
    # horizontal-plane coefficients (see the README's sensitivity note)
    assert 2 * radius2 == pytest.approx(diameter_m, abs=0.5)
    assert x[IX["z"]] == pytest.approx(30.0, abs=0.5)


def test_horizontal_plane_is_stable_and_rudder_turns_to_port(params):
    lm = horizontal_plane(params, 2.0)
    eigs = lm.eigenvalues()
    assert np.sum(np.abs(eigs) < 1e-9) == 1 and np.all(eigs.real < 1e-9)
    assert lm.B[1, 0] < 0


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_a_state_is_finite_only_when_every_entry_is():
    """is_finite_state's fast path (a finite sum) and its fallback (a sum that overflowed) agree with every entry."""
    from infante_sim.model import is_finite_state

    state = [0.1 * i for i in range(16)]
    assert is_finite_state(state)
    for bad in (math.nan, math.inf, -math.inf):
        for index in (0, 7, 15):
            assert not is_finite_state(state[:index] + [bad] + state[index + 1:])
    assert is_finite_state([1e308, 1e308] + state[2:])  # finite entries whose sum overflows
    assert not is_finite_state([math.inf, -math.inf] + state[2:])  # a sum of NaN from two infinities
