"""Mission scenarios: a YAML file validated into a dataclass (pure, no rclpy).

A scenario says where the vehicle starts, what the water does, what guidance asks, how long
it runs and which controllers it suits. Every error names the field and the value::

    name: circle_depth
    description: ...
    duration_s: 600
    controllers: [mpc, gs]          # which of mpc, gs, open_loop make sense here
    initial: {depth_m: 10, speed_mps: 2.0, heading_rad: 0.0}
    current: {north_mps: 0, east_mps: 0, down_mps: 0, gm_sigma_mps: 0, gm_time_constant_s: 60}
    noise: {depth_m: 0, attitude_rad: 0, rate_rad_s: 0, velocity_mps: 0}
    envelope: {max_pitch_rad: 1.0, above_surface_m: 1.0, silent_s: 3.0}   # where the run has lost the vehicle
    guidance: {...}                 # guidance_node parameters (see guidance_node.PARAMETERS)
    open_loop: {bow_plane_rad: 0, stern_plane_rad: 0, rudder_rad: 0.2, thrust_n: 141.6}
    mpc: {preset: tuned}
    seed: 0
    navigation: truth               # truth | estimated: what the controllers fly on (infante_nav's EKF)
    sensors:                        # with navigation: estimated (all optional)
      water_depth_m: 100            # the sea floor (the DVL's altitude; bottom lock within its range)
      initial_position_sigma_m: 1.0 # how well the start is known, per axis
      dvl_dropouts: [[200, 260]]    # (start, end) [s] without bottom lock
      pressure_outliers: [[300, 10, 5.0]]   # (start [s], readings, offset [m])
      gyro_bias_steps: [[150, 0, 0, 1.0e-4]]  # (time [s], x, y, z [rad/s])
      # the unit's errors (the pure core only: scripts/navigation_goals.py; the ROS nodes read sensors.yaml)
      dvl_errors: {scale_factor: 0.003, misalignment_yaw: 0.0087}  # injected (sensors.yaml's DVL entries)
      pressure_errors: {bias_pa: 700, density_error: 3.0}         # injected (and atmosphere_error [Pa])
      dispersed_errors: false       # draw the DVL's errors from config/sensor_spreads.yaml with the seed
      calibration_states: false     # the filter carries the DVL's scale and misalignment states
      gnss_horizontal_noise_m: 0.5  # the receiver's noise per axis [m] (a DGNSS for a calibration leg)
      water_track_noise: [0.005, 0.005]  # the DVL's water track: noise per unit speed [-], offset [m/s]
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any

import yaml
from infante_core.errors import InfanteError
from infante_core.ranges import CURRENT_HORIZONTAL_MPS, CURRENT_VERTICAL_MPS, DEPTH_M, HEADING_RAD, SPEED_MPS

from infante_sim.params import load_parameters
from infante_sim.sensors import MAX_GYRO_BIAS_STEP_RAD_S
from infante_sim.yaml_io import load_yaml

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "config" / "scenarios"
CONTROLLERS = ("mpc", "gs", "open_loop")
#: What the ``mpc`` and ``gs`` sections may set.
MPC_KEYS = ("preset",)
#: Where a run has lost its vehicle (the simulator's ``envelope_*`` parameters; see infante_sim.envelope).
ENVELOPE_DEFAULTS = {"max_pitch_rad": 1.0, "above_surface_m": 1.0, "silent_s": 3.0}
GS_KEYS = ()
NAVIGATION_SOURCES = ("truth", "estimated")
#: The ``sensors`` section's defaults (see the module docstring).
SENSOR_DEFAULTS = {"water_depth_m": 100.0, "initial_position_sigma_m": 1.0, "dvl_dropouts": [],
                   "pressure_outliers": [], "gyro_bias_steps": [], "dvl_errors": {}, "pressure_errors": {},
                   "dispersed_errors": False,
                   "calibration_states": False, "gnss_horizontal_noise_m": None, "water_track_noise": None}
#: The sensors section's keys about the unit's errors and what the filter is told: flown on the pure core.
UNIT_ERROR_KEYS = ("dvl_errors", "pressure_errors", "dispersed_errors", "calibration_states",
                   "gnss_horizontal_noise_m", "water_track_noise")
#: The DVL errors a scenario may inject, with the largest magnitude each may take.
DVL_ERROR_LIMITS = {"scale_factor": 0.05, "misalignment_roll": 0.1, "misalignment_pitch": 0.1,
                    "misalignment_yaw": 0.1, "lever_arm_x": 5.0, "lever_arm_y": 5.0, "lever_arm_z": 5.0,
                    "sound_speed_error": 100.0}
PRESSURE_ERROR_LIMITS = {"bias_pa": 1.0e5, "density_error": 50.0, "atmosphere_error": 1.0e4}
_NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")


class ScenarioError(InfanteError, ValueError):
    """A scenario file that cannot be used; the message names the field and the value."""


def _number(where: str, value: Any, low: float = -math.inf, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where} must be a finite number, got {value!r}")
    if not low <= value <= high:
        raise ScenarioError(f"{where} = {value!r} is outside [{low}, {high}]")
    return float(value)


def _known_fields(raw: dict, known, prefix: str, origin: str) -> None:
    """ScenarioError naming every field of ``raw`` not in ``known`` (``prefix`` the section's dotted name)."""
    unknown = sorted(set(raw) - set(known))
    if unknown:
        raise ScenarioError(f"{origin}: unknown field(s) {[f'{prefix}.{u}' for u in unknown]} "
                            f"(known: {[f'{prefix}.{k}' for k in known]})")


def _flag(where: str, value: Any) -> bool:
    """``value`` when it is true or false, else ScenarioError naming ``where`` and the value."""
    if not isinstance(value, bool):
        raise ScenarioError(f"{where} must be true or false, got {value!r}")
    return value


def _section(doc: dict, key: str, allowed: dict[str, tuple[float, float, float]], origin: str) -> dict:
    raw = doc.get(key) or {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{origin}: '{key}' must be a mapping, got {raw!r}")
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise ScenarioError(f"{origin}: unknown field(s) {[f'{key}.{u}' for u in unknown]}")
    out = {}
    for name, (default, low, high) in allowed.items():
        out[name] = _number(f"{origin}: {key}.{name}", raw.get(name, default), low, high)
    return out


@dataclasses.dataclass(frozen=True)
class Scenario:
    """A validated mission scenario (see the module docstring for the file format)."""

    name: str
    description: str
    duration_s: float
    controllers: tuple[str, ...]
    initial: dict
    current: dict
    noise: dict
    guidance: dict
    open_loop: dict
    mpc: dict
    gs: dict
    seed: int
    envelope: dict = dataclasses.field(default_factory=lambda: dict(ENVELOPE_DEFAULTS))
    navigation: str = "truth"
    waves: dict | None = None
    sensors: dict = dataclasses.field(default_factory=lambda: dict(SENSOR_DEFAULTS))
    terrain: dict | None = None



def load_scenario(name_or_path: str) -> Scenario:
    """A scenario by name (``config/scenarios/<name>.yaml``) or by path to a YAML file.

    Raises
    ------
    ScenarioError
        Naming the file, the field and the value (or why the file cannot be read).
    """
    doc, path = read_named_yaml(name_or_path, _scenario_dir(), "scenario", ScenarioError)
    return scenario_from_document(doc, str(path))


def read_named_yaml(name_or_path: str, directory: Path, kind: str, error: type[ValueError]) -> tuple[Any, Path]:
    """The parsed YAML of ``directory/<name>.yaml`` or of a file path, and its path.

    Raises ``error`` (one line) naming the file and why it cannot be used: no such name (with
    the known ones), a directory, unreadable, not YAML.
    """
    given = Path(name_or_path)
    known = sorted(p.stem for p in directory.glob("*.yaml"))
    if given.is_dir():
        raise error(f"{kind} '{name_or_path}' is a directory; give a {kind} name {known} or a YAML file")
    if given.is_file():
        path = given
    elif given.suffix or len(given.parts) > 1:
        raise error(f"no {kind} file '{name_or_path}'")
    else:
        path = directory / f"{name_or_path}.yaml"
        if not path.is_file():
            raise error(f"no {kind} named '{name_or_path}' (known: {known}); or give a YAML file's path")
    try:
        return load_yaml(path.read_text(encoding="utf-8")), path
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{path}: cannot be read ({exc})") from exc
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from exc


def list_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    return sorted(p.stem for p in _scenario_dir().glob("*.yaml"))


def _scenario_dir() -> Path:
    return config_dir("scenarios")


def config_dir(kind: str) -> Path:
    """``config/<kind>`` of this package: in the source tree, else in the installed share directory."""
    here = SCENARIO_DIR.parent / kind
    if here.is_dir():
        return here
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("infante_missions")) / "config" / kind


def scenario_from_document(doc: Any, origin: str = "<scenario>") -> Scenario:
    """A scenario from a parsed YAML document; raises ScenarioError naming the field and the value."""
    if not isinstance(doc, dict):
        raise ScenarioError(f"{origin}: a scenario must be a mapping, got {type(doc).__name__}")
    known = {"name", "description", "duration_s", "controllers", "initial", "current", "noise", "guidance",
             "open_loop", "mpc", "gs", "seed", "envelope", "navigation", "sensors", "waves", "terrain"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ScenarioError(f"{origin}: unknown field(s) {unknown}")
    name = doc.get("name")
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ScenarioError(f"{origin}: name must be ASCII letters, digits, '_' or '-' (at most 64), got {name!r}")
    duration = _number(f"{origin}: duration_s", doc.get("duration_s"), 0.1, 1e6)
    controllers = doc.get("controllers", ["mpc", "gs"])
    if not isinstance(controllers, list) or not controllers or any(c not in CONTROLLERS for c in controllers):
        raise ScenarioError(f"{origin}: controllers must be a non-empty list of {CONTROLLERS}, got {controllers!r}")
    rating = load_parameters().depth_rating  # the vehicle's own rating, stricter than DEPTH_M
    initial = _section(doc, "initial", {"depth_m": (10.0, DEPTH_M.low, rating), "speed_mps": (2.0, *SPEED_MPS),
                                        "heading_rad": (0.0, *HEADING_RAD)}, origin)
    current = _section(doc, "current", {"north_mps": (0.0, *CURRENT_HORIZONTAL_MPS),
                                        "east_mps": (0.0, *CURRENT_HORIZONTAL_MPS),
                                        "down_mps": (0.0, *CURRENT_VERTICAL_MPS), "gm_sigma_mps": (0.0, 0.0, 1.0),
                                        "gm_time_constant_s": (60.0, 0.1, 1e5)}, origin)
    noise = _section(doc, "noise", {"depth_m": (0.0, 0.0, 10.0), "attitude_rad": (0.0, 0.0, 1.0),
                                    "rate_rad_s": (0.0, 0.0, 1.0), "velocity_mps": (0.0, 0.0, 5.0)}, origin)
    open_loop = _section(doc, "open_loop", {"bow_plane_rad": (0.0, -1.0, 1.0), "stern_plane_rad": (0.0, -1.0, 1.0),
                                            "rudder_rad": (0.0, -1.0, 1.0), "thrust_n": (141.6, -1000.0, 1000.0)},
                         origin)
    envelope = _section(doc, "envelope", {"max_pitch_rad": (ENVELOPE_DEFAULTS["max_pitch_rad"], 0.1, 1.6),
                                          "above_surface_m": (ENVELOPE_DEFAULTS["above_surface_m"], 0.0, 100.0),
                                          "silent_s": (ENVELOPE_DEFAULTS["silent_s"], 0.0, 3600.0)}, origin)
    guidance = doc.get("guidance") or {}
    if not isinstance(guidance, dict):
        raise ScenarioError(f"{origin}: guidance must be a mapping, got {guidance!r}")
    from infante_control.guidance.core import FIELDS, GuidanceConfigError, GuidanceSettings, build_guidance

    unknown = sorted(set(guidance) - set(FIELDS))
    if unknown:
        raise ScenarioError(f"{origin}: unknown field(s) {[f'guidance.{u}' for u in unknown]}")
    try:
        settings = GuidanceSettings.from_mapping(guidance, depth_rating_m=rating)
    except GuidanceConfigError as exc:  # a setting of the wrong type: the message starts with its name
        raise ScenarioError(f"{origin}: guidance.{exc}") from exc
    try:
        build_guidance(settings, rating)
    except GuidanceConfigError as exc:
        raise ScenarioError(f"{origin}: guidance: {exc}") from exc
    mpc = doc.get("mpc") or {}
    gs = doc.get("gs") or {}
    if not isinstance(mpc, dict) or not isinstance(gs, dict):
        raise ScenarioError(f"{origin}: mpc and gs must be mappings")
    for section, allowed in (("mpc", MPC_KEYS), ("gs", GS_KEYS)):
        unknown = sorted(set(doc.get(section) or {}) - set(allowed))
        if unknown:
            raise ScenarioError(f"{origin}: unknown field(s) {[f'{section}.{u}' for u in unknown]} "
                                f"(known: {[f'{section}.{k}' for k in allowed]})")
    if "preset" in mpc:
        check_mpc_preset(mpc["preset"], f"{origin}: mpc.preset")
    seed = doc.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31:
        raise ScenarioError(f"{origin}: seed must be an integer in [0, 2^31), got {seed!r}")
    navigation = doc.get("navigation", "truth")
    if navigation not in NAVIGATION_SOURCES:
        raise ScenarioError(f"{origin}: navigation must be one of {NAVIGATION_SOURCES}, got {navigation!r}")
    sensors = _sensors_section(doc.get("sensors"), duration, origin)
    waves = _waves_section(doc.get("waves"), navigation, origin)
    terrain = _terrain_section(doc.get("terrain"), navigation, origin)
    return Scenario(name=name, description=str(doc.get("description", "")), duration_s=duration,
                    controllers=tuple(controllers), initial=initial, current=current, noise=noise,
                    guidance=settings.as_dict(), open_loop=open_loop, mpc=dict(mpc), gs=dict(gs),
                    seed=seed, envelope=envelope, navigation=navigation, sensors=sensors, waves=waves,
                    terrain=terrain)


#: A synthetic seabed's fields (infante_sim.seabed.synthetic_seabed's arguments)
SEABED_FIELDS = ("mean_depth_m", "slope_pct", "slope_direction_rad", "slope_from_m", "slope_to_m", "ridges",
                 "roughness_rms_m", "roughness_beta", "north_m", "east_m", "cell_m", "seed")
ALTITUDE_FIELDS = ("altitude_m", "min_altitude_m", "seabed_time_constant_s", "lead_s", "slope_feedforward",
                   "hold_decay_s")


def _terrain_section(raw: Any, navigation: str, origin: str) -> dict | None:
    """The ``terrain`` section: the seabed and the altitude mode's settings.

    ``seabed``: a synthetic one's fields, or ``file`` with ``values`` and ``origin_lat_lon`` (a user's
    GeoTIFF or NetCDF grid).
    The seabed is made (or read) here, so that a bad one is refused when the scenario loads, naming it.
    """
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise ScenarioError(f"{origin}: terrain must be a mapping, got {raw!r}")
    _known_fields(raw, ("seabed",) + ALTITUDE_FIELDS, "terrain", origin)
    if navigation != "estimated":
        raise ScenarioError(f"{origin}: terrain needs navigation: estimated (the DVL's beams give the altitude)")
    seabed = raw.get("seabed")
    if not isinstance(seabed, dict):
        raise ScenarioError(f"{origin}: terrain.seabed must be a mapping (a synthetic seabed's fields, or file: "
                            f"a GeoTIFF or NetCDF grid), got {seabed!r}")
    if "file" in seabed:
        _known_fields(seabed, ("file", "values", "origin_lat_lon"), "terrain.seabed", origin)
        path = Path(str(seabed["file"]))
        if not path.is_absolute() and origin not in ("<scenario>",) and Path(origin).parent.is_dir():
            path = Path(origin).parent / path
        seabed = dict(seabed, file=str(path))
    else:
        _known_fields(seabed, SEABED_FIELDS, "terrain.seabed", origin)
    from infante_control.guidance.altitude import AltitudeConfigError, AltitudeSettings

    altitude = {key: raw[key] for key in ALTITUDE_FIELDS if key in raw}
    try:
        AltitudeSettings(**altitude)
    except AltitudeConfigError as exc:
        raise ScenarioError(f"{origin}: terrain: {exc}") from exc
    out = {"seabed": seabed, **altitude}
    try:
        terrain_seabed(out)
    except (ValueError, TypeError, OSError) as exc:
        raise ScenarioError(f"{origin}: terrain.seabed: {' '.join(str(exc).split())[:240]}") from exc
    return out


def terrain_seabed(terrain: dict):
    """The seabed of a scenario's ``terrain`` section (an :class:`infante_sim.seabed.Seabed`)."""
    from infante_sim.seabed import read_bathymetry, synthetic_seabed

    seabed = terrain["seabed"]
    if "file" in seabed:
        origin = seabed.get("origin_lat_lon")
        return read_bathymetry(seabed["file"], tuple(origin) if origin is not None else None,
                               seabed.get("values", "elevation"))
    args = dict(seabed)
    for key in ("north_m", "east_m"):
        if key in args:
            args[key] = tuple(args[key])
    args["ridges"] = tuple(args.get("ridges", ()))
    return synthetic_seabed(**args)


def _waves_section(raw: Any, navigation: str, origin: str) -> dict | None:
    """The ``waves`` section: a named sea state, where its waves go, its seed, the wave filter, the loads.

    ``wave_filter``: the estimator's wave states and the controllers' wave separator
    (:mod:`infante_nav.wave_separation`); ``loads``: whether the plant feels the waves (default true;
    false: only the pressure sensor reads them, the sea of the navigation round's measurement).

    A scenario with waves flies on the estimate (the pressure sensor reads them: truth would hide that).
    """
    if raw is None:
        return None
    if not isinstance(raw, dict):
        raise ScenarioError(f"{origin}: waves must be a mapping, got {raw!r}")
    _known_fields(raw, ("sea_state", "direction_rad", "seed", "wave_filter", "loads", "hs_m", "tp_s"), "waves",
                  origin)
    if navigation != "estimated":
        raise ScenarioError(f"{origin}: waves need navigation: estimated (the pressure sensor reads them; on "
                            "truth the controllers would not see what a vehicle in waves measures)")
    from infante_sim.waves import SeaStateError, sea_state

    name = raw.get("sea_state", "ss4")
    chosen = {}
    for key, low, high in (("hs_m", 0.0, 20.0), ("tp_s", 1.0, 30.0)):  # inside the name's range, or refused
        if raw.get(key) is not None:
            chosen[key] = _number(f"{origin}: waves.{key}", raw[key], low, high)
    try:
        sea_state(str(name), **chosen)
    except SeaStateError as exc:
        raise ScenarioError(f"{origin}: waves.sea_state: {exc}") from exc
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31:
        raise ScenarioError(f"{origin}: waves.seed must be an integer in [0, 2^31), got {seed!r}")
    wave_filter = _flag(f"{origin}: waves.wave_filter", raw.get("wave_filter", True))
    loads = _flag(f"{origin}: waves.loads", raw.get("loads", True))
    return {"sea_state": str(name), "direction_rad": _number(f"{origin}: waves.direction_rad",
                                                              raw.get("direction_rad", 0.0), -2 * math.pi, 2 * math.pi),
            "seed": seed, "wave_filter": wave_filter, "loads": loads, "hs_m": chosen.get("hs_m"),
            "tp_s": chosen.get("tp_s")}


def _sensors_section(raw: Any, duration_s: float, origin: str) -> dict:
    """The ``sensors`` section validated: numbers in range, fault lists of the right shape."""
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise ScenarioError(f"{origin}: sensors must be a mapping, got {raw!r}")
    _known_fields(raw, SENSOR_DEFAULTS, "sensors", origin)
    out = dict(SENSOR_DEFAULTS)
    out["water_depth_m"] = _number(f"{origin}: sensors.water_depth_m", raw.get("water_depth_m", 100.0), 1.0, 12000.0)
    out["initial_position_sigma_m"] = _number(f"{origin}: sensors.initial_position_sigma_m",
                                              raw.get("initial_position_sigma_m", 1.0), 0.01, 1000.0)
    shapes = {"dvl_dropouts": ("(start, end) [s]", 2), "pressure_outliers": ("(start [s], readings, offset [m])", 3),
              "gyro_bias_steps": ("(time [s], x, y, z [rad/s])", 4)}
    for key, (what, size) in shapes.items():
        items = raw.get(key, [])
        where = f"{origin}: sensors.{key}"
        if not isinstance(items, list):
            raise ScenarioError(f"{where} must be a list of {what}, got {items!r}")
        rows = []
        for item in items:
            numbers = isinstance(item, list) and all(
                not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v) for v in item)
            if not numbers or len(item) != size:
                raise ScenarioError(f"{where}: each entry must be {size} finite numbers {what}, got {item!r}")
            rows.append([float(v) for v in item])
        for row in rows:
            if not 0.0 <= row[0] <= duration_s:
                raise ScenarioError(f"{where}: start {row[0]} s is outside the run [0, {duration_s}] s")
            if key == "dvl_dropouts" and not row[1] > row[0]:
                raise ScenarioError(f"{where}: dropout {row} must end after it starts")
            if key == "pressure_outliers" and not (row[1] == int(row[1]) and 1 <= row[1] <= 10000):
                raise ScenarioError(f"{where}: readings {row[1]} must be a whole number in [1, 10000]")
            if key == "gyro_bias_steps" and max(abs(v) for v in row[1:]) > MAX_GYRO_BIAS_STEP_RAD_S:
                raise ScenarioError(f"{where}: step {row[1:]} rad/s is beyond {MAX_GYRO_BIAS_STEP_RAD_S:g} rad/s "
                                    "(a broken gyro, not a bias)")
        out[key] = rows
    for key, limits in (("dvl_errors", DVL_ERROR_LIMITS), ("pressure_errors", PRESSURE_ERROR_LIMITS)):
        errors = raw.get(key, {})
        if not isinstance(errors, dict):
            raise ScenarioError(f"{origin}: sensors.{key} must be a mapping of errors, got {errors!r}")
        _known_fields(errors, limits, f"sensors.{key}", origin)
        out[key] = {name: _number(f"{origin}: sensors.{key}.{name}", value, -limits[name], limits[name])
                    for name, value in errors.items()}
    for key in ("dispersed_errors", "calibration_states"):
        out[key] = _flag(f"{origin}: sensors.{key}", raw.get(key, False))
    noise = raw.get("gnss_horizontal_noise_m")
    out["gnss_horizontal_noise_m"] = None if noise is None else _number(
        f"{origin}: sensors.gnss_horizontal_noise_m", noise, 0.01, 100.0)
    water = raw.get("water_track_noise")
    if water is not None:
        if not isinstance(water, list) or len(water) != 2:
            raise ScenarioError(f"{origin}: sensors.water_track_noise must be [scale [-], offset [m/s]], got {water!r}")
        out["water_track_noise"] = [_number(f"{origin}: sensors.water_track_noise[0] (scale)", water[0], 1e-4, 0.1),
                                    _number(f"{origin}: sensors.water_track_noise[1] (offset)", water[1], 1e-4, 0.5)]
    return out


def initial_position_error(seed: int, sigma_m: float):
    """The navigation filter's error at the start [m] (N, E, D), drawn from its stated sigma.

    The same draw on the pure core and in the ROS stack, so that both start from the same estimate.
    """
    import numpy as np

    return np.random.default_rng(seed + 100).normal(0.0, sigma_m, 3)


def check_mpc_preset(preset: Any, where: str) -> str:
    """The preset's name when the MPC presets file has it; else ScenarioError naming the known ones."""
    from infante_control.mpc.autopilot import preset_names

    names = preset_names()
    if not isinstance(preset, str) or preset not in names:
        raise ScenarioError(f"{where} must be one of {names}, got {preset!r}")
    return preset


def controller_period(scenario: Scenario, controller: str) -> float:
    """The control period [s] the run uses (the simulator waits for commands at its multiples)."""
    if controller == "mpc":
        from infante_control.mpc.autopilot import load_preset

        return load_preset(scenario.mpc.get("preset", "tuned")).vertical.sample_time_s
    return 0.1


BAG_COMPRESSIONS = ("zstd", "lz4", "none")


def compression_problem(compression: str) -> str:
    """'' for a bag compression the recorder takes (zstd, zstd:LEVEL with LEVEL 1..22, lz4, none), else why not."""
    kind, colon, level = str(compression).partition(":")
    if kind in BAG_COMPRESSIONS and not colon:
        return ""
    if kind == "zstd" and level.isdigit() and 1 <= int(level) <= 22:
        return ""
    return f"compression = {compression!r} is not one of {', '.join(BAG_COMPRESSIONS)} or zstd:LEVEL (LEVEL 1..22)"


def run_topics(scenario: Scenario, controller: str) -> list[str]:
    """The stack topics one run of ``scenario`` with ``controller`` publishes: what its bag and live view declare.

    The simulator's clock, vehicle state, frames and hull always; the estimate's odometry, depth and
    /tf from the filter and the sensors and the truth from the simulator on a run flown on the
    estimate (GNSS among them: it has messages only while the vehicle is at the surface);
    guidance's setpoint and path, its aim point on a path, and the controller's command and
    status with a closed loop (the open loop only commands); the MPC's predicted path with the
    MPC. A topic no node of the run publishes is left out, so no reader lists a topic that stays
    empty (tests/test_missions.py runs each kind of run and compares).
    """
    from infante_ros import topics as t

    names = [t.CLOCK, t.ODOMETRY, t.DEPTH, t.WATER_VELOCITY, t.ACTUATOR_STATE, t.ACTUATOR_COMMAND, t.TF, t.TF_STATIC,
             t.VEHICLE_MARKER]
    if controller != "open_loop":
        names += [t.SETPOINT, t.PATH, t.CONTROLLER_STATUS]
        if scenario.guidance.get("path", "none") != "none":
            names.append(t.LOS_TARGET)  # the aim point on the path
    if controller == "mpc":
        names.append(t.MPC_PREDICTION)
    if scenario.navigation == "estimated":
        names += [t.IMU, t.DVL, t.PRESSURE, t.GNSS, t.GROUND_TRUTH]
    return [spec.name for spec in t.STACK_TOPICS if spec in names]


def stack_parameters(scenario: Scenario, controller: str, bag: str | None,
                     compression: str = "zstd") -> dict[str, dict[str, Any]]:
    """Every node's parameters for one run: {"sim": {...}, "guidance": {...}, controller: {...}, "recorder": {...}}.

    ``compression`` is the bag's MCAP chunk compression (``zstd``, the default, at level 3;
    ``zstd:LEVEL`` for another level, 1-22; ``lz4`` or ``none``).

    Lockstep: the simulator waits at multiples of the controller's period for the command,
    guidance publishes at the same period, the controller waits for that setpoint.
    """
    if controller not in scenario.controllers:
        raise ScenarioError(f"scenario '{scenario.name}' does not run controller '{controller}' "
                            f"(it runs {list(scenario.controllers)})")
    period = controller_period(scenario, controller)
    listeners = 1 + (controller != "open_loop") + (bag is not None)  # odometry subscribers to wait for
    c, n, i = scenario.current, scenario.noise, scenario.initial
    plan: dict[str, dict[str, Any]] = {
        "sim": {"mode": "lockstep", "dt_s": 0.01, "command_period_s": period, "duration_s": scenario.duration_s,
                "wait_for_subscribers": listeners, "initial_depth_m": i["depth_m"],
                "initial_speed_mps": i["speed_mps"], "initial_heading_rad": i["heading_rad"],
                "current_north_mps": c["north_mps"], "current_east_mps": c["east_mps"],
                "current_down_mps": c["down_mps"], "current_gm_sigma_mps": c["gm_sigma_mps"],
                "current_gm_time_constant_s": c["gm_time_constant_s"], "noise_depth_std_m": n["depth_m"],
                "noise_attitude_std_rad": n["attitude_rad"], "noise_rate_std_rad_s": n["rate_rad_s"],
                "noise_velocity_std_mps": n["velocity_mps"], "seed": scenario.seed,
                "envelope_max_pitch_rad": scenario.envelope["max_pitch_rad"],
                "envelope_above_surface_m": scenario.envelope["above_surface_m"],
                "envelope_silent_s": scenario.envelope["silent_s"]},
    }
    if scenario.navigation == "estimated":
        nav = scenario.sensors
        pure_only = [f"sensors.{k}" for k in UNIT_ERROR_KEYS if nav.get(k) != SENSOR_DEFAULTS[k]]
        pure_only += ["waves"] if scenario.waves is not None else []
        pure_only += ["terrain"] if scenario.terrain is not None else []
        if pure_only:
            raise ScenarioError(f"{scenario.name}: {', '.join(pure_only)} are flown on the pure core only "
                                "(scripts/robustness.py, navigation_goals.py, sea_goals.py, terrain_goals.py); "
                                "the ROS nodes read sensors.yaml as it is")
        flat = {key: [float(v) for row in nav[key] for v in row] or [0.0]
                for key in ("dvl_dropouts", "pressure_outliers", "gyro_bias_steps")}
        # the sim then publishes the sensors, the truth and no odometry: it waits for the IMU's readers too
        plan["sim"].update(navigation="estimated", sensor_seed=scenario.seed, water_depth_m=nav["water_depth_m"],
                           wait_for_sensor_subscribers=1 + (bag is not None), **flat)
        error = initial_position_error(scenario.seed, nav["initial_position_sigma_m"])
        plan["nav"] = {"initial_north_m": float(error[0]), "initial_east_m": float(error[1]),
                       # the launch depth as the pressure sensor gives it (the filter also starts from a
                       # pressure reading that reaches it before the first IMU reading)
                       "initial_depth_m": i["depth_m"],
                       "initial_position_sigma_m": nav["initial_position_sigma_m"],
                       "initial_speed_mps": i["speed_mps"]}
    if controller == "open_loop":
        plan["open_loop"] = {"period_s": period, **scenario.open_loop}
    else:
        plan["guidance"] = dict(scenario.guidance, period_s=period)
        if controller == "mpc":
            plan["mpc"] = {"preset": scenario.mpc.get("preset", "tuned"), "initial_speed_mps": i["speed_mps"]}
        else:
            plan["gs"] = {"initial_speed_mps": i["speed_mps"]}
    if bag is not None:
        problem = compression_problem(compression)
        if problem:
            raise ScenarioError(problem)
        kind, _, level = compression.partition(":")
        plan["recorder"] = {"bag": bag, "log_time": "stamp", "compression": kind,  # lockstep: log = stamp
                            "topics": run_topics(scenario, controller)}
        if level:
            plan["recorder"]["zstd_level"] = int(level)
    return plan
