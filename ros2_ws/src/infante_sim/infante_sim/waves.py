"""Irregular waves: a sea state as data, realised as a sum of regular components (linear wave theory). No rclpy.

**The spectrum** (Fossen, Handbook, 2nd ed., ch. 10): the modified Pierson-Moskowitz spectrum in
the significant height Hs [m] and the peak period Tp [s],
``S_PM(w) = 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (wp / w)^4)``, ``wp = 2 pi / Tp``, and JONSWAP,
``S_J(w) = A_gamma S_PM(w) gamma^r``, ``r = exp(-(w - wp)^2 / (2 sigma^2 wp^2))``, sigma 0.07 below
the peak and 0.09 above, with ``A_gamma = 1 - 0.287 ln(gamma)`` keeping Hs (Goda's normalisation;
gamma 3.3 for the North Sea, 1 is Pierson-Moskowitz). **Directional spreading**: the cosine-2s law
``D(theta) proportional to cos^(2s)((theta - theta_0) / 2)``, normalised over the circle
(``spreading_s`` 0: long-crested, every component along the mean direction).

**The realisation**: N frequencies between 0.3 wp and 4 wp (each drawn inside its bin, so that
the sum does not repeat), M directions, amplitudes ``a = sqrt(2 S(w) D(theta) dw dtheta)``, phases
uniform; all from one seed, so a run repeats exactly. Deep water (``k = w^2 / g``), or a finite
depth (``w^2 = g k tanh(k h)``).

**Kinematics** at a point NED (x north, y east, z down from the still surface [m]) and time t [s],
each component travelling *towards* ``beta`` (from north, clockwise) with phase
``phi = w t - k (x cos beta + y sin beta) + eps``: the elevation ``eta = sum a cos phi`` (up); the
particle velocity, horizontal ``a w E cos phi`` along beta and vertical ``a w E sin phi`` up, with
``E = exp(-k z)`` (deep water; ``cosh(k (h - z)) / sinh(k h)`` and its sinh companion in finite
depth); their time derivatives; the dynamic pressure ``rho g a E' cos phi`` (``E' = exp(-k z)``, or
``cosh(k (h - z)) / cosh(k h)``). All linear in the amplitudes. The pressure sensor reads the
dynamic pressure (:class:`infante_sim.sensors.SensorSuite` with a field); the plant feels the
waves' flow and first-order loads (:mod:`infante_sim.wave_loads`, ``Simulator(waves=...)``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from infante_core.errors import InfanteError

G = 9.81  # [m/s^2]
RHO = 1025.0  # sea water [kg/m^3]
SPECTRA = ("jonswap", "pierson_moskowitz")


class SeaStateError(InfanteError, ValueError):
    """A sea state that cannot be realised; the message names the field and the value."""


def _finite(name: str, value, low: float, high: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not low <= value <= high:
        raise SeaStateError(f"sea state {name} must be a finite number in [{low:g}, {high:g}] {unit}, got {value!r}")
    return float(value)


@dataclasses.dataclass(frozen=True)
class SeaState:
    """A directional wave spectrum (see the module docstring); angles [rad], NED, the direction waves go *to*."""

    hs_m: float = 1.88
    tp_s: float = 8.8
    spectrum: str = "jonswap"
    gamma: float = 3.3
    mean_direction_rad: float = 0.0
    spreading_s: float = 0.0
    water_depth_m: float = math.inf
    components: int = 60
    directions: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        _finite("hs_m", self.hs_m, 0.0, 20.0, "m")
        _finite("tp_s", self.tp_s, 1.0, 30.0, "s")
        if self.spectrum not in SPECTRA:
            raise SeaStateError(f"sea state spectrum must be one of {SPECTRA}, got {self.spectrum!r}")
        _finite("gamma", self.gamma, 1.0, 10.0, "")
        _finite("mean_direction_rad", self.mean_direction_rad, -2 * math.pi, 2 * math.pi, "rad")
        _finite("spreading_s", self.spreading_s, 0.0, 100.0, "")
        if not (self.water_depth_m == math.inf or (math.isfinite(self.water_depth_m) and self.water_depth_m > 1.0)):
            raise SeaStateError(f"sea state water_depth_m must be > 1 m or inf, got {self.water_depth_m!r}")
        for name, low, high in (("components", 1, 2000), ("directions", 1, 180)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
                raise SeaStateError(f"sea state {name} must be a whole number in [{low}, {high}], got {value!r}")
        if self.spreading_s == 0.0 and self.directions != 1:
            raise SeaStateError("sea state directions must be 1 for long-crested waves (spreading_s 0)")

    def density(self, w) -> np.ndarray:
        """S(w) [m^2 s / rad] at the frequencies ``w`` [rad/s]."""
        w = np.asarray(w, dtype=float)
        wp = 2.0 * math.pi / self.tp_s
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            pm = np.where(w > 0, 5.0 / 16.0 * self.hs_m ** 2 * wp ** 4 * w ** -5.0 * np.exp(-1.25 * (wp / w) ** 4), 0.0)
        if self.spectrum == "pierson_moskowitz" or self.gamma == 1.0:
            return pm
        sigma = np.where(w <= wp, 0.07, 0.09)
        r = np.exp(-((w - wp) ** 2) / (2.0 * sigma ** 2 * wp ** 2))
        return (1.0 - 0.287 * math.log(self.gamma)) * pm * self.gamma ** r


def sea_state_table() -> dict:
    """config/sea_states.yaml: name -> ``hs_range_m``, ``hs_m``, ``tp_range_s``, ``tp_s``."""
    from infante_sim.params import config_file
    from infante_sim.yaml_io import load_yaml

    return load_yaml(config_file("sea_states.yaml").read_text(encoding="utf-8"))


def sea_state(name: str, **changes) -> SeaState:
    """A named sea state (``ss2`` .. ``ss6``, config/sea_states.yaml) at its representative Hs and Tp, changed.

    An ``hs_m`` or ``tp_s`` among the changes must lie in the name's range (SeaStateError otherwise).
    """
    table = sea_state_table()
    if name not in table:
        raise SeaStateError(f"sea state {name!r} is not one of {sorted(table)}")
    entry = table[name]
    state = SeaState(**{"hs_m": entry["hs_m"], "tp_s": entry["tp_s"], **changes})
    for key, value in (("hs_range_m", state.hs_m), ("tp_range_s", state.tp_s)):
        low, high = entry[key]
        if not low <= value <= high:
            raise SeaStateError(f"sea state {name}: {key[:2]} {value:g} is outside its range [{low:g}, {high:g}]")
    return state


def wave_number(w: np.ndarray, depth_m: float) -> np.ndarray:
    """The wave numbers k [rad/m] of the frequencies ``w`` [rad/s]: deep water w^2 / g, else w^2 = g k tanh(k h)."""
    k = np.asarray(w, dtype=float) ** 2 / G
    if math.isinf(depth_m):
        return k
    for _ in range(50):
        kh = np.minimum(k * depth_m, 350.0)  # beyond it, tanh is 1 and cosh^-2 is 0 to the last digit
        f = G * k * np.tanh(kh) - w ** 2
        df = G * np.tanh(kh) + G * k * depth_m / np.cosh(kh) ** 2
        step = f / df
        k = k - step
        if np.all(np.abs(step) < 1e-12 * np.maximum(k, 1e-12)):
            break
    return k


@dataclasses.dataclass(frozen=True)
class WaveField:
    """The realised components of a sea state, arrays of one length.

    Frequency w [rad/s], wave number k [rad/m], amplitude a [m], direction beta [rad] (towards, from
    north) and phase eps [rad]; ``depth_m`` the water depth (inf: deep water).
    """

    w: np.ndarray
    k: np.ndarray
    a: np.ndarray
    beta: np.ndarray
    eps: np.ndarray
    depth_m: float = math.inf

    @classmethod
    def realise(cls, sea: SeaState) -> WaveField:
        """The components of ``sea`` (see the module docstring), seeded by ``sea.seed``."""
        rng = np.random.default_rng(sea.seed)
        wp = 2.0 * math.pi / sea.tp_s
        edges = np.linspace(0.3 * wp, 4.0 * wp, sea.components + 1)
        dw = np.diff(edges)
        w = edges[:-1] + dw * rng.random(sea.components)
        if sea.directions == 1:
            theta, dtheta, spread = np.array([sea.mean_direction_rad]), np.array([1.0]), np.array([1.0])
        else:
            rel = np.linspace(-math.pi, math.pi, sea.directions, endpoint=False) + math.pi / sea.directions
            raw = np.abs(np.cos(rel / 2.0)) ** (2.0 * sea.spreading_s)
            dtheta = np.full(sea.directions, 2.0 * math.pi / sea.directions)
            spread = raw / np.sum(raw * dtheta)
            theta = sea.mean_direction_rad + rel
        s = sea.density(w)
        a = np.sqrt(2.0 * np.outer(s * dw, spread * dtheta)).ravel()
        ww = np.repeat(w, len(theta))
        beta = np.tile(theta, len(w))
        eps = rng.uniform(0.0, 2.0 * math.pi, len(a))
        return cls(ww, wave_number(ww, sea.water_depth_m), a, beta, eps, sea.water_depth_m)

    def _phase(self, t: float, north_m: float, east_m: float) -> np.ndarray:
        return self.w * t - self.k * (north_m * np.cos(self.beta) + east_m * np.sin(self.beta)) + self.eps

    def _decay(self, depth_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(horizontal, vertical, pressure) decay of each component at ``depth_m`` below the still surface."""
        z = max(float(depth_m), 0.0)
        if math.isinf(self.depth_m):
            e = np.exp(-self.k * z)
            return e, e, e
        h = self.depth_m
        kh = np.minimum(self.k * h, 700.0)
        return (np.cosh(self.k * (h - z)) / np.sinh(kh), np.sinh(self.k * (h - z)) / np.sinh(kh),
                np.cosh(self.k * (h - z)) / np.cosh(kh))

    def elevation(self, t: float, north_m: float = 0.0, east_m: float = 0.0) -> float:
        """The surface elevation [m, up] at (north, east) and t."""
        return float(np.sum(self.a * np.cos(self._phase(t, north_m, east_m))))

    def pressure(self, t: float, north_m: float, east_m: float, depth_m: float) -> float:
        """The dynamic pressure [Pa] at a point and t (:meth:`kinematics`' ``pressure_pa``, alone)."""
        phi = self._phase(t, north_m, east_m)
        return float(RHO * G * np.sum(self.a * self._decay(depth_m)[2] * np.cos(phi)))

    def peak_frequency(self) -> float:
        """The frequency [rad/s] of the component with the most energy (of the summed directions)."""
        energy: dict[float, float] = {}
        for w, a in zip(self.w.tolist(), self.a.tolist()):
            energy[w] = energy.get(w, 0.0) + a * a
        return max(energy, key=energy.get)

    def pressure_head_sigma(self, depth_m: float) -> float:
        """The standard deviation [m of water] of the dynamic pressure head at ``depth_m``, at a fixed point."""
        ep = self._decay(depth_m)[2]
        return float(math.sqrt(np.sum((self.a * ep) ** 2) / 2.0))

    def kinematics(self, t: float, north_m: float, east_m: float, depth_m: float) -> dict[str, np.ndarray]:
        """At a point: the particle velocity [m/s] and acceleration [m/s^2] NED, and the dynamic pressure [Pa].

        Returns ``velocity_ned`` (3,), ``acceleration_ned`` (3,) and ``pressure_pa``.
        """
        phi = self._phase(t, north_m, east_m)
        eh, ev, ep = self._decay(depth_m)
        c, s = np.cos(phi), np.sin(phi)
        aw, aw2 = self.a * self.w, self.a * self.w ** 2
        horizontal = np.sum(aw * eh * c * np.cos(self.beta)), np.sum(aw * eh * c * np.sin(self.beta))
        up = np.sum(aw * ev * s)
        acc_h = -np.sum(aw2 * eh * s * np.cos(self.beta)), -np.sum(aw2 * eh * s * np.sin(self.beta))
        acc_up = np.sum(aw2 * ev * c)
        return {"velocity_ned": np.array([horizontal[0], horizontal[1], -up]),
                "acceleration_ned": np.array([acc_h[0], acc_h[1], -acc_up]),
                "pressure_pa": float(RHO * G * np.sum(self.a * ep * c))}
