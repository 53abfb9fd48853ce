"""Monte Carlo campaigns: a YAML file validated into a dataclass, and one dispersed run (pure, no rclpy).

A campaign says which scenarios to fly with which controllers, how to disperse the plant
and the water, what a run must meet, how many runs and from which master seed::

    name: default
    description: ...
    runs: 200                        # per scenario and controller
    seed: 1                          # master seed
    scenarios: [mc_depth_step]       # scenario names or YAML paths (see infante_missions.scenario)
    controllers: [mpc, gs]
    dispersions:
      hydrodynamics_rel: 0.2         # every X_/Y_/Z_/K_/M_/N_ coefficient x U[1 - h, 1 + h]
      mass_rel: 0.02                 # mass and inertias x U[1 - m, 1 + m]
      buoyancy_rel: 0.02             # buoyancy x U[1 - b, 1 + b]
      current_max_mps: 0.3           # horizontal current, speed U[0, max], direction U[-pi, pi]
      current_gm_sigma_mps: 0.0      # Gauss-Markov variation about it (stationary std) ...
      current_gm_time_constant_s: 60 # ... and its correlation time
      fin_lag_rel: 0.0               # fin time constant x U[1 - f, 1 + f]
      speed_rel: 0.0                 # initial and commanded speeds x U[1 - s, 1 + s]
      noise: {depth_m: 0.02, attitude_rad: 0.001, rate_rad_s: 0.001, velocity_mps: 0.01}
      sensors: {dvl.scale_noise: 0.5, ahrs.heading_bias: 0.5}  # a sensor figure x U[1 - s, 1 + s]
      waves: {hs_m: [1.25, 2.5], tp_s: [6.1, 15.2], direction_rad: [-3.14, 3.14]}  # U[low, high] each, and a
                                     # seed of its own; within each scenario's named sea state (waves:)
    criteria:                        # a run passes when each metric is finite and within its bound
      depth_overshoot_pct: {max: 5.0}
      steady_state_error_m: {max: 0.1}
      pitch_max_abs_rad: {max: 0.35}

Reproducible by construction: run ``index``'s random stream is
``numpy.random.SeedSequence(seed).spawn``'s child ``index`` (``SeedSequence(seed,
spawn_key=(index,))``), so what a run draws does not depend on which worker runs it, in which
order, or how many runs the campaign has. The same index draws the same plant for every
scenario and controller (common random numbers: the controllers are compared on the same
plants). The sensor dispersions (``dispersions.sensors``: ``section.entry`` of sensors.yaml ->
relative spread) change the vehicle's sensors only: the navigation filter stays tuned to the
file's figures, as a real one is to its datasheet. They are drawn after everything else, so a
campaign without them draws what it drew before they existed. Their factors are not result
columns (the schema is fixed); they are a function of (seed, index), as every draw is
(:func:`draw_run`). The waves' dispersions (``dispersions.waves``) are drawn after them, for the
same reason; their values are result columns (``wave_hs_m``, ``wave_tp_s``, ``wave_direction_rad``;
0 in a campaign that does not disperse the waves).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from infante_core.errors import InfanteError

from infante_missions.scenario import (
    SENSOR_DEFAULTS,
    UNIT_ERROR_KEYS,
    Scenario,
    ScenarioError,
    config_dir,
    load_scenario,
    read_named_yaml,
)
from infante_sim.params import InfanteParameters, load_parameters
from infante_sim.simulator import CurrentConfig, NoiseConfig

CAMPAIGN_CONTROLLERS = ("mpc", "gs")
#: The dispersion fields: default, low, high.
DISPERSION_FIELDS = {
    "hydrodynamics_rel": (0.2, 0.0, 0.9), "mass_rel": (0.02, 0.0, 0.5), "buoyancy_rel": (0.02, 0.0, 0.5),
    "current_max_mps": (0.3, 0.0, 2.0), "current_gm_sigma_mps": (0.0, 0.0, 1.0),
    "current_gm_time_constant_s": (60.0, 0.1, 1e5), "fin_lag_rel": (0.0, 0.0, 0.9), "speed_rel": (0.0, 0.0, 0.5),
}
NOISE_FIELDS = {"depth_m": (0.02, 0.0, 10.0), "attitude_rad": (0.001, 0.0, 1.0), "rate_rad_s": (0.001, 0.0, 1.0),
                "velocity_mps": (0.01, 0.0, 5.0)}
#: The metrics a criterion may bound, and the columns every result row carries (NaN when a run has none).
METRICS = ("depth_overshoot_pct", "depth_overshoot_m", "depth_overshoot_first_peak_pct", "depth_wander_m",
           "steady_state_error_m", "settling_time_s", "rise_time_s",
           "depth_error_max_m", "depth_iae_m_s", "pitch_max_abs_rad", "cross_track_rms_m", "cross_track_max_m",
           "cross_track_rms_steady_m", "cross_track_max_steady_m", "bow_rms_rad", "stern_rms_rad", "rudder_rms_rad",
           "bow_saturation_time_s", "stern_saturation_time_s", "rudder_saturation_time_s", "max_slack",
           "fallback_steps", "drift_final_pct", "drift_max_pct", "horizontal_error_max_m", "depth_error_rms_m",
           "altitude_min_m", "altitude_error_rms_m", "altitude_error_max_m", "bottom_lock_fraction",
           "heading_error_rms_deg", "nees_in_band_fraction", "outside_3sigma_fraction")
HYDRODYNAMIC = tuple(f.name for f in dataclasses.fields(InfanteParameters)
                     if f.name[:2] in ("X_", "Y_", "Z_", "K_", "M_", "N_"))
#: The drawn parameters of a run other than the hydrodynamic factors (those are ``f_<coefficient>``).
DRAWN = ("mass_factor", "buoyancy_factor", "fin_lag_factor", "speed_factor", "current_north_mps",
         "current_east_mps", "current_speed_mps", "wave_hs_m", "wave_tp_s", "wave_direction_rad",
         "seabed_slope_pct", "seabed_ridge_height_m", "seabed_roughness_rms_m")
#: The waves' dispersions (dispersions.waves): each a [low, high] range drawn uniformly, and its bounds.
WAVE_DISPERSIONS = {"hs_m": (0.0, 20.0), "tp_s": (1.0, 30.0), "direction_rad": (-2 * math.pi, 2 * math.pi)}
#: The seabed's dispersions (dispersions.seabed; a scenario's synthetic seabed): each a [low, high] range.
#: ``slope_pct`` the grade (its sign kept, or drawn with ``slope_sign_random``), ``slope_from_m`` where it
#: starts and ``slope_length_m`` how long it runs; the first ridge's ``ridge_height_m``, ``ridge_width_m``,
#: ``ridge_north_m``; ``roughness_rms_m``; each run its own roughness seed.
SEABED_DISPERSIONS = {"slope_pct": (-100.0, 100.0), "slope_from_m": (-1e4, 1e4), "slope_length_m": (1.0, 1e4),
                      "ridge_height_m": (0.0, 1000.0), "ridge_width_m": (1.0, 1e4), "ridge_north_m": (-1e4, 1e4),
                      "roughness_rms_m": (0.0, 100.0)}


class CampaignError(InfanteError, ValueError):
    """A campaign file that cannot be used; the message names the field and the value."""


def _number(where: str, value: Any, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CampaignError(f"{where} must be a finite number, got {value!r}")
    if not low <= value <= high:
        raise CampaignError(f"{where} = {value!r} is outside [{low}, {high}]")
    return float(value)


def _mapping(where: str, raw: Any, allowed: dict) -> dict:
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise CampaignError(f"{where} must be a mapping, got {raw!r}")
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        field = where.split(": ")[-1]
        raise CampaignError(f"{where}: unknown field(s) {[f'{field}.{u}' for u in unknown]} (known: {sorted(allowed)})")
    return raw


@dataclasses.dataclass(frozen=True)
class Campaign:
    """A validated campaign (see the module docstring for the file format)."""

    name: str
    description: str
    runs: int
    seed: int
    scenarios: tuple[Scenario, ...]
    controllers: tuple[str, ...]
    dispersions: dict
    noise: dict
    criteria: dict  # metric -> {"max": x} and/or {"min": x}
    origin: str = "<campaign>"

    @property
    def fingerprint(self) -> str:
        """A hash of everything that decides a run's result (not ``runs`` nor the description).

        Results on disk carry it: a rerun of the same campaign (even with more runs) continues
        them; a changed campaign refuses to mix with them.
        """
        doc = {"seed": self.seed, "controllers": list(self.controllers), "dispersions": self.dispersions,
               "noise": self.noise, "criteria": self.criteria,
               "scenarios": [dataclasses.asdict(s) for s in self.scenarios]}
        return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:16]

    def run_keys(self) -> list[tuple[str, str, int]]:
        """Every run of the campaign as (scenario, controller, index), in a fixed order."""
        return [(s.name, c, i) for s in self.scenarios for c in self.controllers for i in range(self.runs)]

    def scenario(self, name: str) -> Scenario:
        """The campaign's scenario called ``name``."""
        return next(s for s in self.scenarios if s.name == name)


def load_campaign(name_or_path: str) -> Campaign:
    """A campaign by name (``config/campaigns/<name>.yaml``) or by path; CampaignError names the field."""
    doc, path = read_named_yaml(name_or_path, campaign_dir(), "campaign", CampaignError)
    return campaign_from_document(doc, str(path))


def campaign_dir() -> Path:
    """Where the shipped campaigns are (the source tree, else the installed share directory)."""
    return config_dir("campaigns")


def campaign_from_document(doc: Any, origin: str = "<campaign>") -> Campaign:
    """A campaign from a parsed YAML document; raises CampaignError naming the field and the value."""
    if not isinstance(doc, dict):
        raise CampaignError(f"{origin}: a campaign must be a mapping, got {type(doc).__name__}")
    known = {"name", "description", "runs", "seed", "scenarios", "controllers", "dispersions", "criteria"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise CampaignError(f"{origin}: unknown field(s) {unknown} (known: {sorted(known)})")
    name = doc.get("name")
    if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum() or len(name) > 64:
        raise CampaignError(f"{origin}: name must be letters, digits, '_' or '-' (at most 64), got {name!r}")
    runs = doc.get("runs", 200)
    if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= 10_000_000:
        raise CampaignError(f"{origin}: runs must be an integer in [1, 10000000], got {runs!r}")
    seed = doc.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise CampaignError(f"{origin}: seed must be an integer in [0, 2^63), got {seed!r}")
    names = doc.get("scenarios")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise CampaignError(f"{origin}: scenarios must be a non-empty list of scenario names or paths, got {names!r}")
    scenarios = []
    for i, entry in enumerate(names):
        path = Path(entry)
        if not path.is_absolute() and len(path.parts) > 1 and origin != "<campaign>":
            path = Path(origin).parent / path  # relative to the campaign file
        try:
            scenarios.append(load_scenario(str(path) if path.suffix else entry))
        except ScenarioError as exc:
            raise CampaignError(f"{origin}: scenarios[{i}]: {exc}") from exc
    if len({s.name for s in scenarios}) != len(scenarios):
        raise CampaignError(f"{origin}: scenarios names the same scenario twice: {[s.name for s in scenarios]}")
    controllers = doc.get("controllers", list(CAMPAIGN_CONTROLLERS))
    if (not isinstance(controllers, list) or not controllers or len(set(controllers)) != len(controllers)
            or any(c not in CAMPAIGN_CONTROLLERS for c in controllers)):
        raise CampaignError(f"{origin}: controllers must be a list of distinct {CAMPAIGN_CONTROLLERS}, "
                            f"got {controllers!r}")
    for s in scenarios:
        missing = [c for c in controllers if c not in s.controllers]
        if missing:
            raise CampaignError(f"{origin}: scenario '{s.name}' does not run controller(s) {missing}")
    raw = _mapping(f"{origin}: dispersions", doc.get("dispersions"),
                   {**DISPERSION_FIELDS, "noise": None, "sensors": None, "waves": None, "seabed": None})
    dispersions = {k: _number(f"{origin}: dispersions.{k}", raw.get(k, d), lo, hi)
                   for k, (d, lo, hi) in DISPERSION_FIELDS.items()}
    raw_noise = _mapping(f"{origin}: dispersions.noise", raw.get("noise"), NOISE_FIELDS)
    noise = {k: _number(f"{origin}: dispersions.noise.{k}", raw_noise.get(k, d), lo, hi)
             for k, (d, lo, hi) in NOISE_FIELDS.items()}
    sensors = _sensor_dispersions(f"{origin}: dispersions.sensors", raw.get("sensors"))
    if sensors:  # absent otherwise: a campaign without them keeps the fingerprint it had before they existed
        dispersions["sensors"] = sensors
    waves = _wave_dispersions(f"{origin}: dispersions.waves", raw.get("waves"), scenarios)
    if waves:  # the same
        dispersions["waves"] = waves
    seabed = _seabed_dispersions(f"{origin}: dispersions.seabed", raw.get("seabed"), scenarios)
    if seabed:  # the same
        dispersions["seabed"] = seabed
    raw_criteria = doc.get("criteria")
    if not isinstance(raw_criteria, dict) or not raw_criteria:
        raise CampaignError(f"{origin}: criteria must be a non-empty mapping metric -> {{max: x}} or {{min: x}}, "
                            f"got {raw_criteria!r}")
    criteria = {}
    for metric, bound in raw_criteria.items():
        if metric not in METRICS:
            raise CampaignError(f"{origin}: criteria.{metric} is not a metric (known: {list(METRICS)})")
        bound = _mapping(f"{origin}: criteria.{metric}", bound, {"max": None, "min": None})
        if not bound:
            raise CampaignError(f"{origin}: criteria.{metric} needs 'max' and/or 'min'")
        criteria[metric] = {k: _number(f"{origin}: criteria.{metric}.{k}", v, -1e9, 1e9) for k, v in bound.items()}
    return Campaign(name=name, description=str(doc.get("description", "")), runs=runs, seed=seed,
                    scenarios=tuple(scenarios), controllers=tuple(controllers), dispersions=dispersions, noise=noise,
                    criteria=criteria, origin=origin)


def _wave_dispersions(where: str, raw: Any, scenarios) -> dict[str, list[float]]:
    """``hs_m`` / ``tp_s`` / ``direction_rad`` -> [low, high].

    Every scenario must have waves, and its named sea state must hold the ranges.
    """
    if raw is None:
        return {}
    out = _ranges(where, raw, WAVE_DISPERSIONS)
    from infante_sim.waves import sea_state_table

    table = sea_state_table()
    for s in scenarios:
        if s.waves is None:
            raise CampaignError(f"{where}: scenario '{s.name}' has no waves section to disperse")
        entry = table[s.waves["sea_state"]]
        for key, name in (("hs_m", "hs_range_m"), ("tp_s", "tp_range_s")):
            if key in out and not (entry[name][0] <= out[key][0] and out[key][1] <= entry[name][1]):
                raise CampaignError(f"{where}.{key} {out[key]} leaves scenario '{s.name}''s sea state "
                                    f"{s.waves['sea_state']} ({name} {entry[name]})")
    return out


def _ranges(where: str, raw: Any, fields: dict) -> dict[str, list[float]]:
    """``key`` -> [low, high] for the keys of ``fields`` given in ``raw``, each within its bounds."""
    raw = _mapping(where, raw, fields)
    out = {}
    for key, (low, high) in fields.items():
        if key not in raw:
            continue
        pair = raw[key]
        if not isinstance(pair, list) or len(pair) != 2:
            raise CampaignError(f"{where}.{key} must be a range [low, high], got {pair!r}")
        lo, hi = (_number(f"{where}.{key}", v, low, high) for v in pair)
        if lo > hi:
            raise CampaignError(f"{where}.{key} must be [low, high] with low <= high, got {pair!r}")
        out[key] = [lo, hi]
    return out


def _seabed_dispersions(where: str, raw: Any, scenarios) -> dict[str, list[float]]:
    """:data:`SEABED_DISPERSIONS`' keys -> [low, high]; every scenario must have a synthetic seabed."""
    if raw is None:
        return {}
    out = _ranges(where, raw, SEABED_DISPERSIONS)
    for s in scenarios:
        if s.terrain is None or "file" in s.terrain["seabed"]:
            raise CampaignError(f"{where}: scenario '{s.name}' has no synthetic seabed to disperse")
    return out


def _sensor_dispersions(where: str, raw: Any) -> dict[str, float]:
    """``section.entry`` -> relative spread in [0, 0.9], each a figure of sensors.yaml."""
    from infante_sim.sensors import load_sensor_parameters

    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise CampaignError(f"{where} must be a mapping 'section.entry' -> spread, got {raw!r}")
    nominal = load_sensor_parameters()
    known = sorted(f"{section.name}.{entry.name}" for section in dataclasses.fields(nominal)
                   for entry in dataclasses.fields(getattr(nominal, section.name))
                   if entry.name not in ("rate_hz", "datum_latitude", "datum_longitude"))
    out = {}
    for key in sorted(raw):
        if key not in known:
            raise CampaignError(f"{where}.{key} is not a sensor figure that can be dispersed (known: {known})")
        out[key] = _number(f"{where}.{key}", raw[key], 0.0, 0.9)
    return out


def dispersed_sensors(draw: RunDraw):
    """The vehicle's sensor parameters of one run: the file's figures x the drawn factors (None: none drawn)."""
    if not draw.sensor_factors:
        return None
    from infante_sim.sensors import load_sensor_parameters

    params = load_sensor_parameters()
    sections: dict[str, dict] = {}
    for key, factor in draw.sensor_factors.items():
        section, entry = key.split(".")
        sections.setdefault(section, {})[entry] = getattr(getattr(params, section), entry) * factor
    return dataclasses.replace(params, **{s: dataclasses.replace(getattr(params, s), **e) for s, e in sections.items()})


# ----------------------------------------------------------------------------- one run
@dataclasses.dataclass(frozen=True)
class RunDraw:
    """What run ``index`` draws: coefficient factors, mass/buoyancy/fin-lag/speed factors, current, seed."""

    index: int
    factors: dict  # hydrodynamic coefficient -> multiplier
    mass_factor: float
    buoyancy_factor: float
    fin_lag_factor: float
    speed_factor: float
    current_ned: tuple[float, float, float]  # mean current [m/s], NED
    noise_seed: int
    sensor_factors: dict = dataclasses.field(default_factory=dict)  # "section.entry" -> multiplier
    waves: dict = dataclasses.field(default_factory=dict)  # hs_m, tp_s, direction_rad (those drawn), seed
    seabed: dict = dataclasses.field(default_factory=dict)  # SEABED_DISPERSIONS' keys (those drawn), seed

    def columns(self) -> dict:
        """The drawn parameters as flat result columns."""
        out = {f"f_{k}": v for k, v in self.factors.items()}
        out.update(mass_factor=self.mass_factor, buoyancy_factor=self.buoyancy_factor,
                   fin_lag_factor=self.fin_lag_factor, speed_factor=self.speed_factor,
                   current_north_mps=self.current_ned[0], current_east_mps=self.current_ned[1],
                   current_speed_mps=math.hypot(*self.current_ned[:2]))
        out.update({f"s_{k}": v for k, v in self.sensor_factors.items()})
        out.update(wave_hs_m=self.waves.get("hs_m", 0.0), wave_tp_s=self.waves.get("tp_s", 0.0),
                   wave_direction_rad=self.waves.get("direction_rad", 0.0),
                   seabed_slope_pct=self.seabed.get("slope_pct", 0.0),
                   seabed_ridge_height_m=self.seabed.get("ridge_height_m", 0.0),
                   seabed_roughness_rms_m=self.seabed.get("roughness_rms_m", 0.0))
        return out


def run_stream(seed: int, index: int) -> np.random.Generator:
    """Run ``index``'s random generator: child ``index`` of ``SeedSequence(seed)`` (see the module docstring)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


def draw_run(campaign: Campaign, index: int) -> RunDraw:
    """The dispersions of run ``index``; a function of (master seed, index, dispersions) only."""
    d = campaign.dispersions
    rng = run_stream(campaign.seed, index)
    h = d["hydrodynamics_rel"]
    factors = {name: float(rng.uniform(1 - h, 1 + h)) for name in HYDRODYNAMIC}
    mass = float(rng.uniform(1 - d["mass_rel"], 1 + d["mass_rel"]))
    buoyancy = float(rng.uniform(1 - d["buoyancy_rel"], 1 + d["buoyancy_rel"]))
    speed, heading = float(rng.uniform(0, d["current_max_mps"])), float(rng.uniform(-math.pi, math.pi))
    fin_lag = float(rng.uniform(1 - d["fin_lag_rel"], 1 + d["fin_lag_rel"]))
    speed_factor = float(rng.uniform(1 - d["speed_rel"], 1 + d["speed_rel"]))
    noise_seed = int(rng.integers(2**31 - 2))
    # drawn last: a campaign without sensor dispersions draws what it drew before they existed
    sensors = {key: float(rng.uniform(1 - s, 1 + s)) for key, s in d.get("sensors", {}).items()}
    waves = {key: float(rng.uniform(lo, hi)) for key, (lo, hi) in d.get("waves", {}).items()}  # after the sensors
    if waves:
        waves["seed"] = int(rng.integers(2**31 - 1))
    seabed = {key: float(rng.uniform(lo, hi)) for key, (lo, hi) in d.get("seabed", {}).items()}  # after the waves
    if seabed:
        seabed["seed"] = int(rng.integers(2**31 - 1))
    return RunDraw(index, factors, mass, buoyancy, fin_lag, speed_factor,
                   (speed * math.cos(heading), speed * math.sin(heading), 0.0), noise_seed, sensors, waves, seabed)


def perturbed_plant(params: InfanteParameters, draw: RunDraw) -> InfanteParameters:
    """The plant of one dispersed run (the controllers keep the nominal model)."""
    changes = {name: getattr(params, name) * f for name, f in draw.factors.items()}
    changes.update(mass=params.mass * draw.mass_factor, inertia_x=params.inertia_x * draw.mass_factor,
                   inertia_y=params.inertia_y * draw.mass_factor, inertia_z=params.inertia_z * draw.mass_factor,
                   buoyancy_ratio=params.buoyancy_ratio * draw.buoyancy_factor / draw.mass_factor,
                   fin_time_constant=params.fin_time_constant * draw.fin_lag_factor)
    return params.replace(**changes)


def dispersed_scenario(scenario: Scenario, campaign: Campaign, draw: RunDraw) -> Scenario:
    """The scenario of one run: its speeds scaled, the drawn current and the campaign's noise added."""
    f = draw.speed_factor
    guidance = dict(scenario.guidance, speed_mps=scenario.guidance["speed_mps"] * f,
                    speed_final_mps=scenario.guidance["speed_final_mps"] * f)
    c = scenario.current
    current = dict(c, north_mps=c["north_mps"] + draw.current_ned[0], east_mps=c["east_mps"] + draw.current_ned[1],
                   gm_sigma_mps=max(c["gm_sigma_mps"], campaign.dispersions["current_gm_sigma_mps"]),
                   gm_time_constant_s=(campaign.dispersions["current_gm_time_constant_s"]
                                       if campaign.dispersions["current_gm_sigma_mps"] > 0
                                       else c["gm_time_constant_s"]))
    noise = {k: max(scenario.noise[k], campaign.noise[k]) for k in scenario.noise}
    initial = dict(scenario.initial, speed_mps=scenario.initial["speed_mps"] * f)
    waves = scenario.waves
    if draw.waves:  # the drawn sea: Hs, Tp, where it goes, its own realisation
        waves = dict(waves, **draw.waves)
    terrain = scenario.terrain
    if draw.seabed:  # the drawn seabed: the scenario's synthetic one with the drawn figures
        terrain = dict(terrain, seabed=dispersed_seabed_fields(terrain["seabed"], draw.seabed))
    return dataclasses.replace(scenario, guidance=guidance, current=current, noise=noise, initial=initial,
                               seed=draw.noise_seed, waves=waves, terrain=terrain)


def dispersed_seabed_fields(seabed: dict, drawn: dict) -> dict:
    """A synthetic seabed's fields with a run's drawn figures (:data:`SEABED_DISPERSIONS`) put in."""
    out = dict(seabed, seed=drawn["seed"])
    if "slope_pct" in drawn:
        out["slope_pct"] = drawn["slope_pct"]
    if "slope_from_m" in drawn or "slope_length_m" in drawn:
        start = drawn.get("slope_from_m", seabed.get("slope_from_m", 0.0) or 0.0)
        length = drawn.get("slope_length_m", (seabed.get("slope_to_m") or start + 200.0) - start)
        out["slope_from_m"], out["slope_to_m"] = start, start + length
    if any(key.startswith("ridge_") for key in drawn):
        ridges = [dict(r) for r in seabed.get("ridges", ())] or [{}]
        for key in ("height_m", "width_m", "north_m"):
            if f"ridge_{key}" in drawn:
                ridges[0][key] = drawn[f"ridge_{key}"]
        out["ridges"] = ridges
    if "roughness_rms_m" in drawn:
        out["roughness_rms_m"] = drawn["roughness_rms_m"]
    return out


def judge(metrics: dict, criteria: dict) -> list[str]:
    """The criteria a run fails, as "metric=value > bound" strings (empty: it passes)."""
    if metrics.get("diverged"):
        return [f"diverged ({metrics['diverged']})"]
    if metrics.get("lost"):
        return [f"lost the vehicle ({metrics['lost']})"]
    failed = []
    for metric, bound in criteria.items():
        value = metrics.get(metric, math.nan)
        value = math.nan if value is None else float(value)
        if not math.isfinite(value):
            failed.append(f"{metric}={value}")
        elif "max" in bound and value > bound["max"]:
            failed.append(f"{metric}={value:.4g} > {bound['max']:g}")
        elif "min" in bound and value < bound["min"]:
            failed.append(f"{metric}={value:.4g} < {bound['min']:g}")
    return failed


def margin(metrics: dict, criteria: dict) -> float:
    """How close a run came to failing: the largest metric / bound ratio (> 1 fails; inf when diverged)."""
    if metrics.get("diverged") or metrics.get("lost"):
        return math.inf
    ratios = []
    for metric, bound in criteria.items():
        value = metrics.get(metric, math.nan)
        value = math.nan if value is None else float(value)
        if not math.isfinite(value):
            return math.inf
        if "max" in bound and bound["max"] > 0:
            ratios.append(value / bound["max"])
        if "min" in bound and value > 0:
            ratios.append(bound["min"] / value)
    return max(ratios, default=0.0)


@functools.lru_cache(maxsize=4)
def _nominal() -> InfanteParameters:
    return load_parameters()


@functools.lru_cache(maxsize=8)
def _controller_parts(controller: str, preset: str):
    """What building an autopilot reads from disk, once per process (the bank, the preset)."""
    if controller == "mpc":
        from infante_control.mpc.autopilot import load_preset

        return load_preset(preset)
    from infante_control.scheduled.bank import load_bank

    return load_bank(params=_nominal())


def make_autopilot(controller: str, scenario: Scenario):
    """The nominal-model autopilot for ``controller`` on ``scenario`` (its initial speed)."""
    from infante_control.mpc.autopilot import MpcAutopilot
    from infante_control.scheduled.autopilot import GsAutopilot

    speed = scenario.initial["speed_mps"]
    if controller == "mpc":
        return MpcAutopilot(_nominal(), _controller_parts("mpc", scenario.mpc.get("preset", "tuned")), speed)
    return GsAutopilot(_nominal(), _controller_parts("gs", ""), initial_speed=speed)


def run_scenario_core(scenario: Scenario, controller: str, plant: InfanteParameters | None = None,
                      sensors=None, guidance=None) -> dict:
    """One run of ``scenario`` on the pure core (no ROS): the closed-loop result dict (series and metrics).

    ``sensors``: the vehicle's sensor parameters when the scenario flies on the estimate (the file's by default).
    ``guidance``: the guidance core to fly (default: built from the scenario's section), for a caller
    that looks into it afterwards (a path follower's adapted coefficients).

    Raises SimulationDiverged or ValueError when the plant or the loop gives out.
    """
    from infante_control.guidance.core import build_guidance
    from infante_missions.closed_loop import run
    from infante_sim.simulator import Simulator

    plant = plant or _nominal()
    c, n, i = scenario.current, scenario.noise, scenario.initial
    sea = scenario_waves(scenario)
    sim = Simulator(plant, dt=0.01, initial_depth=i["depth_m"], initial_speed=i["speed_mps"],
                    initial_heading=i["heading_rad"],
                    current=CurrentConfig((c["north_mps"], c["east_mps"], c["down_mps"]), c["gm_sigma_mps"],
                                          c["gm_time_constant_s"]),
                    noise=NoiseConfig(n["depth_m"], n["attitude_rad"], n["rate_rad_s"], n["velocity_mps"]),
                    seed=scenario.seed, waves=sea if sea is not None and scenario.waves["loads"] else None)
    if guidance is None:
        guidance = build_guidance(scenario.guidance, plant.depth_rating)
    out = run(sim, make_autopilot(controller, scenario), guidance, scenario.duration_s,
              navigation=navigation_setup(scenario, sensors))
    lost = envelope_breach(out["odometry"], scenario.envelope, plant.depth_rating)
    if scenario.terrain is not None:
        lost = lost or _terrain_metrics(out, scenario)
    if lost:
        out["metrics"]["lost"] = lost
    return out


#: The hull's half-height [m]: a true altitude of the origin below it is the hull on the seabed
HULL_CLEARANCE_M = 0.5


def _terrain_metrics(out: dict, scenario: Scenario) -> str:
    """The altitude mode's figures into ``out['metrics']`` (the true altitude's).

    Returns where the hull hit the seabed, or "".
    """
    e = out["estimate"]
    true_altitude, t = e["true_altitude"], e["t"]
    asked = float(scenario.terrain.get("altitude_m", 10.0))
    late = t > 30.0
    m = out["metrics"]
    m["altitude_min_m"] = float(np.nanmin(true_altitude))
    error = true_altitude[late] - asked
    m["altitude_error_rms_m"] = float(np.sqrt(np.nanmean(error ** 2))) if late.any() else math.nan
    m["altitude_error_max_m"] = float(np.nanmax(np.abs(error))) if late.any() else math.nan
    m["bottom_lock_fraction"] = float(np.mean(np.isfinite(e["altitude"])))
    hit = np.flatnonzero(true_altitude < HULL_CLEARANCE_M)
    if hit.size:
        i = int(hit[0])
        return f"hit the seabed: altitude {float(true_altitude[i]):.2f} m at t = {float(t[i]):.2f} s"
    return ""


def envelope_breach(odometry: dict, envelope: dict, depth_rating_m: float) -> str:
    """Where a pure-core run first left the scenario's envelope (the true state), as the simulator node says it; "".

    The node stops its run there (exit 3); the pure core flies on, so that the series show what
    followed, and says it here: ``metrics['lost']``, which fails the run in a campaign (:func:`judge`).
    """
    from infante_sim.envelope import Envelope

    bounds = Envelope(envelope["max_pitch_rad"], envelope["above_surface_m"], depth_rating_m, silent_s=0.0)
    z, theta, t = odometry["z"], odometry["theta"], odometry["t"]
    out = (~np.isfinite(z) | ~np.isfinite(theta) | (z < -bounds.above_surface_m) | (z > bounds.depth_rating_m)
           | (np.abs(theta) > bounds.max_pitch_rad))
    if not out.any():
        return ""
    i = int(np.argmax(out))
    return bounds.breach(float(t[i]), float(z[i]), float(theta[i]), float(t[i]))


def scenario_waves(scenario: Scenario):
    """The sea of ``scenario`` realised (an :class:`infante_sim.waves.WaveField`), or None on a flat sea."""
    if scenario.waves is None:
        return None
    from infante_sim.waves import WaveField, sea_state

    w = scenario.waves
    chosen = {key: w[key] for key in ("hs_m", "tp_s") if w.get(key) is not None}  # the name's values otherwise
    return WaveField.realise(sea_state(w["sea_state"], mean_direction_rad=w["direction_rad"], seed=w["seed"],
                                       **chosen))


def navigation_setup(scenario: Scenario, sensors=None):
    """What :func:`infante_missions.closed_loop.run` needs to fly ``scenario`` on the estimate (None on truth).

    ``sensors`` the vehicle's sensor parameters (a campaign's dispersed ones; the file's by default);
    the filter stays tuned to the file's, as a real filter is to its datasheet. The scenario's unit
    errors (``sensors.dvl_errors``, ``pressure_errors``, ``dispersed_errors``) go to the vehicle's
    sensors only; the filter is told the datasheet, the mounting drawing's lever arm and, with
    ``calibration_states``, the spreads its calibration states start from
    (:mod:`infante_sim.sensor_dispersion`); a scenario's waves to the pressure sensor, and to the
    filter with ``waves.wave_filter`` (their loads go to the plant, :func:`run_scenario_core`).
    """
    if scenario.navigation != "estimated":
        return None
    import dataclasses

    from infante_missions.closed_loop import NavigationSetup
    from infante_sim.sensor_dispersion import dispersed_sensors, filter_sensors, load_error_spreads
    from infante_sim.sensors import SensorFaults, load_sensor_parameters

    s = scenario.sensors
    faults = SensorFaults(tuple(tuple(d) for d in s["dvl_dropouts"]),
                          tuple((a, int(n), off) for a, n, off in s["pressure_outliers"]),
                          tuple(tuple(g) for g in s["gyro_bias_steps"]))
    told = None
    if any(s[key] != SENSOR_DEFAULTS[key] for key in UNIT_ERROR_KEYS):
        base = sensors or load_sensor_parameters()
        if s["gnss_horizontal_noise_m"] is not None:  # the receiver is what it is, and the filter knows it
            base = dataclasses.replace(base, gnss=dataclasses.replace(base.gnss,
                                                                      horizontal_noise=s["gnss_horizontal_noise_m"]))
        if s["water_track_noise"] is not None:  # the DVL's water track, its datasheet told to the filter
            scale, offset = s["water_track_noise"]
            base = dataclasses.replace(base, dvl=dataclasses.replace(
                base.dvl, water_track_scale_noise=scale, water_track_offset_noise=offset))
        spreads = load_error_spreads() if (s["dispersed_errors"] or s["calibration_states"]) else None
        told = filter_sensors(base, spreads, s["calibration_states"], s["dispersed_errors"])
        vehicle = dispersed_sensors(base, spreads, scenario.seed) if s["dispersed_errors"] else base
        if s["dvl_errors"]:
            vehicle = dataclasses.replace(vehicle, dvl=dataclasses.replace(vehicle.dvl, **s["dvl_errors"]))
        if s["pressure_errors"]:
            vehicle = dataclasses.replace(vehicle, pressure=dataclasses.replace(vehicle.pressure,
                                                                                **s["pressure_errors"]))
        sensors = vehicle
    waves = scenario_waves(scenario)
    wave_filter = waves is not None and scenario.waves["wave_filter"]
    seabed = altitude = None
    if scenario.terrain is not None:
        from infante_control.guidance.altitude import AltitudeSettings
        from infante_missions.scenario import ALTITUDE_FIELDS, terrain_seabed

        seabed = terrain_seabed(scenario.terrain)
        altitude = AltitudeSettings(**{k: scenario.terrain[k] for k in ALTITUDE_FIELDS if k in scenario.terrain})
    return NavigationSetup(sensors=sensors, filter_sensors=told, faults=faults, water_depth_m=s["water_depth_m"],
                           seed=scenario.seed, initial_position_sigma_m=s["initial_position_sigma_m"], waves=waves,
                           wave_filter=wave_filter, wave_direction_rad=(scenario.waves or {}).get("direction_rad", 0.0),
                           seabed=seabed, altitude=altitude)


def run_one(campaign: Campaign, scenario_name: str, controller: str, index: int) -> dict:
    """One campaign run: a flat result row (parameters, metrics, pass/fail, wall time, worker).

    A pure function of (campaign, scenario, controller, index) but for ``wall_s``, ``worker``
    and ``finished_unix``.
    """
    from infante_sim.simulator import SimulationDiverged

    start = time.perf_counter()
    draw = draw_run(campaign, index)
    scenario = dispersed_scenario(campaign.scenario(scenario_name), campaign, draw)
    try:
        out = run_scenario_core(scenario, controller, perturbed_plant(_nominal(), draw), dispersed_sensors(draw))
        metrics = dict(out["metrics"], **out.get("navigation", {}))
    except (SimulationDiverged, ValueError) as exc:
        metrics = {"diverged": " ".join(str(exc).split())[:200]}
    failed = judge(metrics, campaign.criteria)
    row = {"campaign": campaign.name, "fingerprint": campaign.fingerprint, "scenario": scenario_name,
           "controller": controller, "index": index, "seed": campaign.seed}
    row.update(draw.columns())
    for key in METRICS:
        value = metrics.get(key)
        row[key] = float(value) if isinstance(value, (int, float)) and value is not None else math.nan
    # "diverged": why the run ended short of its metrics: the simulation's divergence, or where it lost the vehicle
    row.update(success=not failed, failed=";".join(failed),
               diverged=str(metrics.get("diverged") or metrics.get("lost") or ""),
               margin=margin(metrics, campaign.criteria), wall_s=time.perf_counter() - start,
               worker=_worker_name(), finished_unix=time.time())
    return row


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        import os
        import socket

        return f"{socket.gethostname()}:{os.getpid()}"


#: The columns that depend on where and when a run ran, not on what it computed.
WHERE_AND_WHEN = ("wall_s", "worker", "finished_unix")
