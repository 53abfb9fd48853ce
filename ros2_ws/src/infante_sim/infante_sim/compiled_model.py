"""The 6-DOF model's RK4 step compiled with numba (pure core, no rclpy).

:class:`infante_sim.model.InfanteModel` stays the reference. The model's equations are
written once, in :func:`infante_sim.model.state_rates`; numba compiles that very function
and an RK4 loop with the reference's stages, so the two agree to the last bits (tested to
1e-12 per step over dispersed states and commands, ``tests/test_compiled_model.py``). Why
numba: it compiles the scalar Python of the model as written (no second source in C or
Cython to keep in step with the paper's equations), it
is maintained with wheels for every CPython and NumPy we use, and its on-disk cache
(``cache=True``) means a process pays the compilation once per machine, not once per run:
a campaign worker loads the machine code from the cache in a few milliseconds.

The cache lives next to the model's source (``__pycache__``) or, when that is not writable, in
``NUMBA_CACHE_DIR``. :func:`compile_seconds` reports what the first call cost in this process.

Which plant runs is chosen by :func:`plant_kind`: ``INFANTE_PLANT=python`` in the
environment selects the Python reference everywhere (the benchmarks' baseline); the default
is the compiled one.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

import infante_core.frames as frames
import numpy as np
from infante_core.errors import InputError
from numba import njit
from numba.extending import register_jitable

import infante_sim.model as model_module
import infante_sim.wave_loads as wave_module
from infante_sim.model import NO_WAVES, InfanteModel

PLANT_KINDS = ("compiled", "python")
N_COEFFICIENTS = 57


def plant_kind(requested: str | None = None) -> str:
    """The plant to use: ``requested``, else ``$INFANTE_PLANT``, else ``"compiled"``.

    Raises ValueError naming the value when it is not one of :data:`PLANT_KINDS`.
    """
    kind = requested if requested is not None else os.environ.get("INFANTE_PLANT", "compiled")
    if kind not in PLANT_KINDS:
        raise InputError(f"plant must be one of {', '.join(PLANT_KINDS)}, got {kind!r} (INFANTE_PLANT)")
    return kind


def coefficient_vector(model: InfanteModel) -> np.ndarray:
    """The reference model's 57 coefficients (:attr:`InfanteModel.coefficients`) as a float64 array."""
    return np.array(model.coefficients, dtype=np.float64)


register_jitable(model_module._clip)  # state_rates calls it: the same function, compiled where it is called
_rates = njit(cache=True, nogil=True)(model_module.state_rates)
#: the waves' inputs at a time and a state (infante_sim.wave_loads.wave_inputs, the same function, compiled)
register_jitable(wave_module._add_component)
wave_inputs = njit(cache=True, nogil=True)(wave_module.wave_inputs)
_FLAT = np.zeros(11)


@njit(cache=True, nogil=True)
def rk4_step(x, command, dt, current, substeps, c, wave):
    """Classic RK4 over ``dt`` [s] in ``substeps`` substeps; returns the new state (float64[16]).

    The same stages and the same order of operations as :meth:`InfanteModel.step`; ``wave`` the
    waves' eleven inputs held over the step (zeros: a flat sea).
    """
    h = dt / substeps
    state = x.copy()
    s = np.empty(16)
    for _ in range(substeps):
        k1 = _rates(state, command, current, wave, c)
        for i in range(16):
            s[i] = state[i] + 0.5 * h * k1[i]
        k2 = _rates(s, command, current, wave, c)
        for i in range(16):
            s[i] = state[i] + 0.5 * h * k2[i]
        k3 = _rates(s, command, current, wave, c)
        for i in range(16):
            s[i] = state[i] + h * k3[i]
        k4 = _rates(s, command, current, wave, c)
        h6 = h / 6.0
        for i in range(16):
            state[i] = state[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return state


@njit(cache=True, nogil=True)
def rk4_step_in_waves(x, command, dt, current, substeps, c, t, field, water_depth, stations, strip_mass, added,
                      wave):
    """:func:`rk4_step` with the waves' inputs taken first, at ``t`` [s] and ``x``, into ``wave`` (one call)."""
    wave_inputs(t, x, field, water_depth, stations, strip_mass, added, wave)
    return rk4_step(x, command, dt, current, substeps, c, wave)


@njit(cache=True, nogil=True)
def derivatives(x, command, current, c, wave):
    """d/dt of the state (float64[16]), for the oracle tests."""
    k = _rates(x, command, current, wave, c)
    out = np.empty(16)
    for i in range(16):
        out[i] = k[i]
    return out


_ned_to_body = njit(cache=True, nogil=True)(frames.ned_to_body)  # the frames module's own function, compiled

#: Which of the 13 standard normal draws of a sample perturbs each of a measurement's 16 values
#: (position 3, attitude 3, velocity over ground 3, rate 3, depth 1, velocity through water 3:
#: the speed log shares the ground velocity's draws).
NOISE_DRAW_OF_VALUE = np.array(list(range(13)) + [6, 7, 8])


@njit(cache=True, nogil=True)
def advance_measured(x, command, dt, substeps, c, current, current_mean, gm_a, gm_b, kicks, sigmas, draws,
                     draw_of_value, first_step, field, water_depth, stations, strip_mass, added):
    """``len(kicks)`` steps, each followed by the sensors' reading (Simulator.step, then measure_flat).

    The same order of operations as those two, step by step. ``first_step`` the simulator's step count
    before the first (step i's waves are taken at ``(first_step + i + 0.5) dt``, as
    :meth:`Simulator.step` takes them); the waves' ``field`` ... ``added`` as :func:`infante_sim.wave_loads.wave_inputs`
    takes them (a (6, 0) field: a flat sea).
    ``kicks`` (n, 3): the Gauss-Markov current's draws (``gm_b = 0``: a constant current);
    ``draws`` (n, 13): the sensors' draws (``sigmas`` all 0: no noise). Returns (the states
    (n, 16), the readings without time (n, 16), the currents (n, 3), the steps taken): fewer
    than n when a state became non-finite (the next step's index; nothing after it is valid).
    """
    n = kicks.shape[0]
    states = np.empty((n, 16))
    readings = np.empty((n, 16))
    currents = np.empty((n, 3))
    state = x.copy()
    cur = current.copy()
    gm_on = gm_b != 0.0
    wave = np.zeros(11)
    waves_on = field.shape[1] > 0
    for i in range(n):
        if waves_on:
            wave_inputs((first_step + i + 0.5) * dt, state, field, water_depth, stations, strip_mass, added, wave)
        new = rk4_step(state, command, dt, cur, substeps, c, wave)
        for j in range(16):
            if not np.isfinite(new[j]):
                return states, readings, currents, i
        state = new
        if gm_on:
            for j in range(3):
                cur[j] = current_mean[j] + gm_a * (cur[j] - current_mean[j]) + gm_b * kicks[i, j]
        cb = _ned_to_body((state[3], state[4], state[5]), (cur[0], cur[1], cur[2]))
        r = readings[i]
        for j in range(6):
            r[j] = state[j]
        r[6], r[7], r[8] = state[6] + cb[0], state[7] + cb[1], state[8] + cb[2]
        r[9], r[10], r[11] = state[9], state[10], state[11]
        r[12], r[13], r[14], r[15] = state[2], state[6], state[7], state[8]
        for j in range(16):
            if sigmas[j] != 0.0:
                r[j] = r[j] + sigmas[j] * draws[i, draw_of_value[j]]
        states[i] = state
        currents[i] = cur
    return states, readings, currents, n


_COMPILE_SECONDS: list[float] = []


def compile_seconds() -> float:
    """Wall time [s] the first compiled step took in this process (compilation or cache load)."""
    if not _COMPILE_SECONDS:
        start = time.perf_counter()
        z = np.zeros(16)
        z[6] = 1.0
        rk4_step(z, np.zeros(4), 0.01, np.zeros(3), 1, np.ones(N_COEFFICIENTS), _FLAT)
        derivatives(z, np.zeros(4), np.zeros(3), np.ones(N_COEFFICIENTS), _FLAT)
        rk4_step_in_waves(z, np.zeros(4), 0.01, np.zeros(3), 1, np.ones(N_COEFFICIENTS), 0.0, np.zeros((6, 0)),
                          np.inf, np.zeros((1, 3)), np.ones(1), np.zeros(9), np.zeros(11))
        advance_measured(z, np.zeros(4), 0.01, 1, np.ones(N_COEFFICIENTS), np.zeros(3), np.zeros(3), 0.0, 0.0,
                         np.zeros((1, 3)), np.zeros(16), np.zeros((1, 13)), NOISE_DRAW_OF_VALUE, 0,
                         np.zeros((6, 0)), np.inf, np.zeros((1, 3)), np.ones(1), np.zeros(9))
        _COMPILE_SECONDS.append(time.perf_counter() - start)
    return _COMPILE_SECONDS[0]


class CompiledInfanteModel:
    """The same interface as :class:`InfanteModel` (``derivatives``, ``step``), compiled.

    ``step`` takes and returns plain lists of floats, as the reference does, so the
    simulator and the tests use either one unchanged.
    """

    def __init__(self, reference: InfanteModel):
        self.reference = reference
        self.params = reference.params
        self.coefficients = coefficient_vector(reference)
        compile_seconds()

    def derivatives(self, x: Sequence[float], command: Sequence[float],
                    current_ned: Sequence[float] = (0.0, 0.0, 0.0), wave: Sequence[float] = NO_WAVES) -> list[float]:
        """The state derivative (see :meth:`InfanteModel.derivatives`)."""
        return derivatives(np.asarray(x, dtype=np.float64), np.asarray(command, dtype=np.float64),
                           np.asarray(current_ned, dtype=np.float64), self.coefficients,
                           np.asarray(wave, dtype=np.float64)).tolist()

    def step(self, x: Sequence[float], command: Sequence[float], dt: float,
             current_ned: Sequence[float] = (0.0, 0.0, 0.0), substeps: int = 1,
             wave: Sequence[float] = NO_WAVES) -> list[float]:
        """Advance the state by ``dt`` [s] with RK4 (see :meth:`InfanteModel.step`)."""
        return rk4_step(np.asarray(x, dtype=np.float64), np.asarray(command, dtype=np.float64), float(dt),
                        np.asarray(current_ned, dtype=np.float64), int(substeps), self.coefficients,
                        np.asarray(wave, dtype=np.float64)).tolist()


def plant_model(reference: InfanteModel, kind: str | None = None):
    """The plant to integrate: the compiled model, or the reference itself (see :func:`plant_kind`)."""
    return CompiledInfanteModel(reference) if plant_kind(kind) == "compiled" else reference
