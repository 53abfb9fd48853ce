"""The simulator core: model + actuators + current + sensors + command hygiene (no rclpy).

The node (:mod:`infante_sim.sim_node`) only translates messages and calls this class.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from infante_core.errors import InputError
from infante_core.frames import ned_to_body
from infante_core.samples import DepthSample, OdometrySample, WaterVelocitySample

from infante_sim.compiled_model import (
    NOISE_DRAW_OF_VALUE,
    CompiledInfanteModel,
    advance_measured,
    plant_model,
    rk4_step,
    rk4_step_in_waves,
)
from infante_sim.linearize import trimmed_state
from infante_sim.model import IX, NO_WAVES, InfanteModel, is_finite_state
from infante_sim.params import InfanteParameters
from infante_sim.wave_loads import WaveLoads, no_field
from infante_sim.wave_loads import wave_inputs as python_wave_inputs

#: The command applied when the controller has gone silent for too long: thrust off, both
#: planes pitching the nose up (bow +, stern -) so that any remaining speed carries the
#: vehicle towards the surface, rudder centred. [rad, rad, rad, N]
SAFE_COMMAND = (0.2, -0.2, 0.0, 0.0)


_FLAT_SEA = np.zeros(11)


class SimulationDiverged(RuntimeError):
    """The state became non-finite; the simulator stops and never publishes it.

    Raised by :meth:`Simulator.advance`, ``states`` and ``readings`` are the steps it took before
    the one that diverged (as it returns them); else they are empty.
    """

    def __init__(self, message: str, states: np.ndarray | None = None, readings: np.ndarray | None = None):
        super().__init__(message)
        self.states = np.empty((0, 16)) if states is None else states
        self.readings = np.empty((0, 17)) if readings is None else readings


@dataclasses.dataclass(frozen=True)
class CurrentConfig:
    """Ocean current in NED [m/s]; optional first-order Gauss-Markov variation per axis.

    ``gm_sigma`` is the stationary standard deviation [m/s] of the variation about the
    mean, ``gm_time_constant`` its correlation time [s]; ``gm_sigma = 0`` keeps it constant.
    """

    mean_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gm_sigma: float = 0.0
    gm_time_constant: float = 60.0

    def __post_init__(self) -> None:
        if len(self.mean_ned) != 3 or not all(math.isfinite(c) for c in self.mean_ned):
            raise InputError(f"current mean_ned must be 3 finite numbers [m/s], got {self.mean_ned!r}")
        if not (math.isfinite(self.gm_sigma) and self.gm_sigma >= 0):
            raise InputError(f"current gm_sigma must be >= 0 m/s, got {self.gm_sigma!r}")
        if not (math.isfinite(self.gm_time_constant) and self.gm_time_constant > 0):
            raise InputError(f"current gm_time_constant must be > 0 s, got {self.gm_time_constant!r}")


@dataclasses.dataclass(frozen=True)
class NoiseConfig:
    """White measurement noise, standard deviations; all zero (off) by default."""

    depth_m: float = 0.0
    attitude_rad: float = 0.0
    rate_rad_s: float = 0.0
    velocity_mps: float = 0.0
    position_m: float = 0.0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (math.isfinite(value) and value >= 0):
                raise InputError(f"noise '{field.name}' must be a standard deviation >= 0, got {value!r}")

    @property
    def enabled(self) -> bool:
        """True when any noise is on."""
        return any(getattr(self, f.name) > 0 for f in dataclasses.fields(self))


@dataclasses.dataclass(frozen=True)
class CommandCheck:
    """What the simulator did with one command."""

    accepted: bool
    saturated: tuple[bool, bool, bool, bool] = (False, False, False, False)
    reason: str = ""


#: A command taken as it was (frozen: one instance serves every such command).
_ACCEPTED = CommandCheck(True)


@dataclasses.dataclass(frozen=True)
class Measurement:
    """What the vehicle's sensors report at one instant (NED/FRD, ground-referenced velocity).

    ``nu_ground`` is the body-frame velocity over ground (water-relative velocity plus the
    current expressed in the body frame); ``nu_water`` the linear part relative to the water
    (the speed log / DVL water track), body FRD [m/s].
    """

    time: float
    position_ned: tuple[float, float, float]
    euler: tuple[float, float, float]
    nu_ground: tuple[float, float, float, float, float, float]
    depth: float
    depth_variance: float
    actuators: tuple[float, float, float, float]
    nu_water: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def odometry(self) -> OdometrySample:
        """The navigation part as a typed NED/FRD sample (position from navigation, not the depth sensor)."""
        x, y, z = self.position_ned
        phi, theta, psi = self.euler
        u, v, w, p, q, r = self.nu_ground
        return OdometrySample(self.time, x, y, z, phi, theta, psi, u, v, w, p, q, r)

    def water_velocity(self) -> WaterVelocitySample:
        """The speed log's reading: velocity through the water, body FRD [m/s]."""
        return WaterVelocitySample(self.time, *self.nu_water)

    def depth_sample(self) -> DepthSample:
        """The depth sensor's reading."""
        return DepthSample(self.time, self.depth, self.depth_variance)


class Simulator:
    """A fixed-step simulation of INFANTE.

    Parameters
    ----------
    params : InfanteParameters
    dt : float
        Step [s]; the command is held over a step.
    substeps : int
        RK4 substeps per step.
    initial_state : sequence of 16 floats, optional
        Defaults to trimmed level flight at ``initial_speed`` [m/s] and ``initial_depth`` [m].
    command_timeout : float
        Sim time [s] without a valid command after which :data:`SAFE_COMMAND` is applied
        (0 disables).
    plant : str, optional
        ``"compiled"`` (numba, :mod:`infante_sim.compiled_model`) or ``"python"`` (the
        reference model); default ``$INFANTE_PLANT`` or compiled. Both give the same states
        to the last bits.
    waves : infante_sim.waves.WaveField, optional
        The sea the plant flies in: its flow and first-order loads (:mod:`infante_sim.wave_loads`)
        at the step's starting state and middle time, held over the step. None: a flat sea.
    """

    def __init__(self, params: InfanteParameters, dt: float = 0.01, substeps: int = 1,
                 initial_state: Sequence[float] | None = None, initial_speed: float = 2.0,
                 initial_depth: float = 0.0, initial_heading: float = 0.0,
                 current: CurrentConfig | None = None, noise: NoiseConfig | None = None,
                 seed: int = 0, command_timeout: float = 0.0, plant: str | None = None, waves=None):
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be > 0 s, got {dt!r}")
        if int(substeps) < 1:
            raise InputError(f"substeps must be >= 1, got {substeps!r}")
        if not (math.isfinite(command_timeout) and command_timeout >= 0):
            raise InputError(f"command_timeout must be >= 0 s, got {command_timeout!r}")
        self.params = params
        self.model = plant_model(InfanteModel(params), plant)
        self._compiled = isinstance(self.model, CompiledInfanteModel)
        self._arrays_of: list = [None, None]  # the command and current tuples that _arrays hold
        self._arrays: list = [None, None]
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.current_config = current or CurrentConfig()
        self.noise = noise or NoiseConfig()
        self.command_timeout = float(command_timeout)
        self.seed = int(seed)
        self.rejected_commands = 0
        self.safe_episodes = 0  # times the command timeout put the safe command on
        self.safe_steps = 0  # steps flown on the safe command
        self._noise_sigmas: np.ndarray | None = None
        self._noise_on = self.noise.enabled
        self.waves = waves
        if waves is None:
            self._wave_args = (no_field(), math.inf, np.zeros((1, 3)), np.ones(1), np.zeros(9))
        else:
            loads = WaveLoads(waves, params)
            self._wave_args = (loads.field, loads.water_depth, loads.stations, loads.strip_mass, loads.added)
        self._wave = np.zeros(11)  # the waves' inputs of the last step (zeros: a flat sea)
        self.reset(initial_state, initial_speed, initial_depth, initial_heading)

    # ------------------------------------------------------------------ lifecycle
    def reset(self, initial_state: Sequence[float] | None = None, speed: float = 2.0,
              depth: float = 0.0, heading: float = 0.0, keep_time: bool = False) -> None:
        """A new state, back to t = 0 (same seeds: a reset run repeats exactly).

        With ``keep_time`` the clock goes on from where it is (a running stack's nodes drop
        any sample older than the last one they took: sim time never goes back under them).
        """
        if initial_state is None:
            if not (math.isfinite(depth) and 0.0 <= depth <= self.params.depth_rating):
                raise InputError(f"initial depth must be within [0, {self.params.depth_rating}] m, got {depth!r}")
            state = trimmed_state(self.params, speed, depth, heading)
        else:
            state = [float(v) for v in initial_state]
            if len(state) != 16 or not is_finite_state(state):
                raise InputError(f"initial_state must be 16 finite numbers, got {initial_state!r}")
        self.state = state
        if not keep_time:
            self.time = 0.0
            self.steps = 0
        self.command = (state[IX["delta_b"]], state[IX["delta_s"]], state[IX["delta_r"]], state[IX["thrust"]])
        self.last_command_time = self.time
        self.in_safe_mode = False
        self._rng_current = np.random.default_rng(self.seed)
        self._rng_noise = np.random.default_rng(self.seed + 1)
        self._last_advance: tuple | None = None  # the last compiled advance: first step, steps taken, states, currents
        self.current_ned = tuple(float(c) for c in self.current_config.mean_ned)

    @property
    def depth(self) -> float:
        """True depth of the vehicle's origin, positive down [m]."""
        return self.state[IX["z"]]

    @property
    def pitch(self) -> float:
        """True pitch angle theta [rad] (NED/FRD, nose up positive)."""
        return self.state[IX["theta"]]

    # ------------------------------------------------------------------ inputs
    def apply_command(self, command: Sequence[float]) -> CommandCheck:
        """Validate and hold a command ``[delta_b, delta_s, delta_r, thrust]`` [rad, rad, rad, N].

        A non-finite or malformed command is rejected (counted; the last valid command is
        held). A command beyond the limits is saturated and flagged.
        """
        p = self.params
        try:  # the common case: four finite floats within the limits, checked in one pass
            bow, stern, rudder, thrust = (float(c) for c in command)
            fin = p.fin_limit
            if (-fin <= bow <= fin and -fin <= stern <= fin and -fin <= rudder <= fin
                    and p.thrust_min <= thrust <= p.thrust_max):
                self.command = (bow, stern, rudder, thrust)
                self.last_command_time = self.time
                self.in_safe_mode = False
                return _ACCEPTED
        except (TypeError, ValueError):
            pass
        try:
            values = [float(c) for c in command]
        except (TypeError, ValueError):
            self.rejected_commands += 1
            return CommandCheck(False, reason=f"command is not numeric: {command!r}")
        if len(values) != 4:
            self.rejected_commands += 1
            return CommandCheck(False, reason=f"command must have 4 components, got {len(values)}")
        names = ("bow_plane_rad", "stern_plane_rad", "rudder_rad", "thrust_n")
        for name, value in zip(names, values):
            if not math.isfinite(value):
                self.rejected_commands += 1
                return CommandCheck(False, reason=f"command field '{name}' is not finite: {value!r}")
        limits = [(-p.fin_limit, p.fin_limit)] * 3 + [(p.thrust_min, p.thrust_max)]
        clipped = []
        saturated = []
        for value, (low, high) in zip(values, limits):
            clipped.append(min(max(value, low), high))
            saturated.append(value < low or value > high)
        self.command = tuple(clipped)
        self.last_command_time = self.time
        self.in_safe_mode = False
        return CommandCheck(True, tuple(saturated))

    # ------------------------------------------------------------------ time
    def step(self) -> None:
        """Advance one step ``dt``. Raises SimulationDiverged if the state becomes non-finite."""
        if (self.command_timeout > 0 and not self.in_safe_mode
                and self.time - self.last_command_time > self.command_timeout + 1e-9):
            self.in_safe_mode = True
            self.safe_episodes += 1
        if self.in_safe_mode:
            self.safe_steps += 1
        command = SAFE_COMMAND if self.in_safe_mode else self.command
        if self._compiled:
            # the command and the current as arrays, made again only when they change (both are tuples)
            if command is not self._arrays_of[0]:
                self._arrays_of[0], self._arrays[0] = command, np.array(command, dtype=float)
            if self.current_ned is not self._arrays_of[1]:
                self._arrays_of[1], self._arrays[1] = self.current_ned, np.array(self.current_ned, dtype=float)
            if self.waves is None:
                new_state = rk4_step(np.array(self.state), self._arrays[0], self.dt, self._arrays[1],
                                     self.substeps, self.model.coefficients, _FLAT_SEA).tolist()
            else:  # the waves' inputs for this step in the same call (see _wave_time)
                new_state = rk4_step_in_waves(np.array(self.state), self._arrays[0], self.dt, self._arrays[1],
                                              self.substeps, self.model.coefficients, self._wave_time(),
                                              *self._wave_args, self._wave).tolist()
        else:
            wave = NO_WAVES
            if self.waves is not None:
                wave = tuple(python_wave_inputs(self._wave_time(), np.array(self.state), *self._wave_args,
                                                self._wave))
            new_state = self.model.step(self.state, command, self.dt, self.current_ned, self.substeps, wave)
        if not is_finite_state(new_state):  # either plant
            raise SimulationDiverged(
                f"state became non-finite at t = {self.time + self.dt:.3f} s (command {command}); "
                "simulation stopped")
        self.state = new_state
        self.steps += 1
        self.time = self.steps * self.dt
        self._update_current()

    def _wave_time(self) -> float:
        """When this step takes the waves' inputs [s]: its middle (with the state of its start).

        Held over the step, the forcing is then centred on it (no lag of half a step in its phase; a
        neutral hull, with nothing to hold its depth, would drift on that lag).
        """
        return (self.steps + 0.5) * self.dt

    def _update_current(self) -> None:
        cfg = self.current_config
        if cfg.gm_sigma <= 0:
            return
        a = math.exp(-self.dt / cfg.gm_time_constant)
        b = cfg.gm_sigma * math.sqrt(1.0 - a * a)
        kicks = self._rng_current.standard_normal(3)
        self.current_ned = tuple(mean + a * (c - mean) + b * k
                                 for c, mean, k in zip(self.current_ned, cfg.mean_ned, kicks))

    # ------------------------------------------------------------------ outputs
    def current_body(self) -> tuple[float, float, float]:
        """The current expressed in the body frame FRD [m/s] (R^T v_c)."""
        return ned_to_body(self.state[3:6], self.current_ned)

    def measure_flat(self) -> tuple[float, ...]:
        """The sensors' view of the current state as 17 floats (noise added when configured).

        ``(t, x, y, z, phi, theta, psi, u, v, w, p, q, r, depth, u_water, v_water, w_water)``:
        sim time [s]; navigation position NED [m], Euler angles [rad], velocity over ground and
        angular rate, body FRD [m/s, rad/s]; the depth sensor's depth [m]; the speed log's velocity
        through the water, body FRD [m/s]. The arrays-only form of :meth:`measure` (the same
        values and the same random draws), for loops that cannot afford an object per sample.
        """
        s = self.state
        cb = self.current_body()
        values = [s[0], s[1], s[2], s[3], s[4], s[5], s[6] + cb[0], s[7] + cb[1], s[8] + cb[2], s[9], s[10], s[11],
                  s[2], s[6], s[7], s[8]]
        if self._noise_on:
            g = self._rng_noise.standard_normal(13)
            # the speed log's noise: the same as the ground velocity's, and the same draw (the
            # draws per sample stay 13, so seeded runs repeat those of before it existed)
            values = (np.array(values) + self._sigmas() * g[NOISE_DRAW_OF_VALUE]).tolist()
        return (self.time, *values)

    def _sigmas(self) -> np.ndarray:
        """The noise's standard deviation of each of measure_flat's 16 values (after the time)."""
        if self._noise_sigmas is None:
            nz = self.noise
            self._noise_sigmas = np.array([nz.position_m] * 3 + [nz.attitude_rad] * 3 + [nz.velocity_mps] * 3
                                          + [nz.rate_rad_s] * 3 + [nz.depth_m] + [nz.velocity_mps] * 3)
        return self._noise_sigmas

    def advance(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``n`` steps, each followed by a reading, in one compiled call.

        The same as ``n`` times :meth:`step` then :meth:`measure_flat`: the same numbers and the
        same random draws.
        Returns (the true states (n, 16), the readings (n, 17) as measure_flat gives them, time
        first). Falls back to the step-by-step loop where :meth:`compiled_advance` says it cannot.
        Raises SimulationDiverged as :meth:`step`, with the steps taken before (its ``states`` and
        ``readings``). :meth:`rewind_advance` takes the simulator back to one of those steps.
        """
        if not self.compiled_advance(n):
            states, readings = [], []
            try:
                for _ in range(n):
                    self.step()
                    states.append(self.state)
                    readings.append(self.measure_flat())
            except SimulationDiverged as exc:
                raise SimulationDiverged(str(exc), np.array(states, dtype=float).reshape(-1, 16),
                                         np.array(readings, dtype=float).reshape(-1, 17)) from None
            return np.array(states, dtype=float).reshape(n, 16), np.array(readings, dtype=float).reshape(n, 17)
        cfg = self.current_config
        if cfg.gm_sigma > 0:
            a = math.exp(-self.dt / cfg.gm_time_constant)
            b = cfg.gm_sigma * math.sqrt(1.0 - a * a)
            kicks = self._rng_current.standard_normal((n, 3))
        else:
            a, b, kicks = 0.0, 0.0, np.zeros((n, 3))
        if self._noise_on:
            sigmas, draws = self._sigmas(), self._rng_noise.standard_normal((n, 13))
        else:
            sigmas, draws = np.zeros(16), np.zeros((n, 13))
        command = self.command
        states, readings, currents, taken = advance_measured(
            np.array(self.state), np.array(command, dtype=float), self.dt, self.substeps, self.model.coefficients,
            np.array(self.current_ned, dtype=float), np.array(cfg.mean_ned, dtype=float), a, b, kicks, sigmas, draws,
            NOISE_DRAW_OF_VALUE, self.steps, *self._wave_args)
        if taken:
            self.state = states[taken - 1].tolist()
            self.current_ned = tuple(currents[taken - 1].tolist())
        first = self.steps
        self._last_advance = (first, taken, states, currents)
        self.steps += taken
        self.time = self.steps * self.dt
        out = np.empty((taken, 17))
        out[:, 0] = np.arange(first + 1, first + taken + 1) * self.dt  # (first + i + 1) dt, as step() counts time
        out[:, 1:] = readings[:taken]
        if taken < n:
            raise SimulationDiverged(
                f"state became non-finite at t = {self.time + self.dt:.3f} s (command {command}); "
                "simulation stopped", states[:taken], out)
        return states, out

    def compiled_advance(self, n: int) -> bool:
        """Whether :meth:`advance` of ``n`` steps runs as one compiled call.

        The compiled plant, outside safe mode, and no switch to it within the ``n`` steps: the
        command timeout (looked at by :meth:`step` before each step, at sim time ``steps * dt``)
        does not expire before the last of them.
        """
        if not self._compiled or self.in_safe_mode:
            return False
        return self.command_timeout <= 0 or (
            (self.steps + n - 1) * self.dt - self.last_command_time <= self.command_timeout + 1e-9)

    def rewind_advance(self, k: int) -> None:
        """Back to just after step ``k`` (0-based) of the last compiled :meth:`advance`: its state, current and time.

        For a caller that finds, in the steps it got, one after which the run ends (a vehicle out
        of its envelope). The random streams stay where the advance left them (a :meth:`reset`
        starts them again from the seed).
        """
        first, taken, states, currents = self._last_advance or (0, 0, None, None)
        if self.steps != first + taken or not 0 <= k < taken:  # none, or the simulator has moved on since
            raise RuntimeError(f"rewind_advance({k}): not a step of the last compiled advance")
        self.state = states[k].tolist()
        self.current_ned = tuple(currents[k].tolist())
        self.steps = first + k + 1
        self.time = self.steps * self.dt

    def measure(self) -> Measurement:
        """The sensors' view of the current state (noise added when configured)."""
        (t, x, y, z, phi, theta, psi, u, v, w, p, q, r, depth, uw, vw, ww) = self.measure_flat()
        s = self.state
        return Measurement(nu_water=(uw, vw, ww), time=t, position_ned=(x, y, z), euler=(phi, theta, psi),
                           nu_ground=(u, v, w, p, q, r), depth=depth, depth_variance=self.noise.depth_m ** 2,
                           actuators=(s[12], s[13], s[14], s[15]))

