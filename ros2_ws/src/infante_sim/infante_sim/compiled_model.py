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

import numpy as np
from numba import njit
from numba.extending import register_jitable

import infante_sim.model as model_module
from infante_sim.model import InfanteModel

PLANT_KINDS = ("compiled", "python")
N_COEFFICIENTS = 57


def plant_kind(requested: str | None = None) -> str:
    """The plant to use: ``requested``, else ``$INFANTE_PLANT``, else ``"compiled"``.

    Raises ValueError naming the value when it is not one of :data:`PLANT_KINDS`.
    """
    kind = requested if requested is not None else os.environ.get("INFANTE_PLANT", "compiled")
    if kind not in PLANT_KINDS:
        raise ValueError(f"plant must be one of {', '.join(PLANT_KINDS)}, got {kind!r} (INFANTE_PLANT)")
    return kind


def coefficient_vector(model: InfanteModel) -> np.ndarray:
    """The reference model's 57 coefficients (:attr:`InfanteModel.coefficients`) as a float64 array."""
    return np.array(model.coefficients, dtype=np.float64)


register_jitable(model_module._clip)  # state_rates calls it: the same function, compiled where it is called
_rates = njit(cache=True, nogil=True)(model_module.state_rates)


@njit(cache=True, nogil=True)
def rk4_step(x, command, dt, current, substeps, c):
    """Classic RK4 over ``dt`` [s] in ``substeps`` substeps; returns the new state (float64[16]).

    The same stages and the same order of operations as :meth:`InfanteModel.step`.
    """
    h = dt / substeps
    state = x.copy()
    s = np.empty(16)
    for _ in range(substeps):
        k1 = _rates(state, command, current, c)
        for i in range(16):
            s[i] = state[i] + 0.5 * h * k1[i]
        k2 = _rates(s, command, current, c)
        for i in range(16):
            s[i] = state[i] + 0.5 * h * k2[i]
        k3 = _rates(s, command, current, c)
        for i in range(16):
            s[i] = state[i] + h * k3[i]
        k4 = _rates(s, command, current, c)
        h6 = h / 6.0
        for i in range(16):
            state[i] = state[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return state


@njit(cache=True, nogil=True)
def derivatives(x, command, current, c):
    """d/dt of the state (float64[16]), for the oracle tests."""
    k = _rates(x, command, current, c)
    out = np.empty(16)
    for i in range(16):
        out[i] = k[i]
    return out


_COMPILE_SECONDS: list[float] = []


def compile_seconds() -> float:
    """Wall time [s] the first compiled step took in this process (compilation or cache load)."""
    if not _COMPILE_SECONDS:
        start = time.perf_counter()
        z = np.zeros(16)
        z[6] = 1.0
        rk4_step(z, np.zeros(4), 0.01, np.zeros(3), 1, np.ones(N_COEFFICIENTS))
        derivatives(z, np.zeros(4), np.zeros(3), np.ones(N_COEFFICIENTS))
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
                    current_ned: Sequence[float] = (0.0, 0.0, 0.0)) -> list[float]:
        """The state derivative (see :meth:`InfanteModel.derivatives`)."""
        return derivatives(np.asarray(x, dtype=np.float64), np.asarray(command, dtype=np.float64),
                           np.asarray(current_ned, dtype=np.float64), self.coefficients).tolist()

    def step(self, x: Sequence[float], command: Sequence[float], dt: float,
             current_ned: Sequence[float] = (0.0, 0.0, 0.0), substeps: int = 1) -> list[float]:
        """Advance the state by ``dt`` [s] with RK4 (see :meth:`InfanteModel.step`)."""
        return rk4_step(np.asarray(x, dtype=np.float64), np.asarray(command, dtype=np.float64), float(dt),
                        np.asarray(current_ned, dtype=np.float64), int(substeps), self.coefficients).tolist()


def plant_model(reference: InfanteModel, kind: str | None = None):
    """The plant to integrate: the compiled model, or the reference itself (see :func:`plant_kind`)."""
    return CompiledInfanteModel(reference) if plant_kind(kind) == "compiled" else reference
