"""A fleet on the pure core: N INFANTEs, each with its own plant, autopilot and path follower, in formation (no rclpy).

Each vehicle follows its own path (the formation as data: :func:`formation_vehicles`) and the
fleet keeps in step by a consensus on the coordination parameters over an acoustic channel
(:mod:`infante_control.coordination.consensus`, :mod:`infante_sim.acoustic`). The loop is the
single vehicle's closed loop (:mod:`.closed_loop`) run side by side: every 0.1 s each vehicle's
autopilot takes its measurement and its guidance's setpoint, whose speed is the coordination's;
in its TDMA slot a vehicle may send its gamma; what the channel delivers reaches the receivers'
coordinators. One clock; every random draw seeded (the plants' noise, the channel): a run
repeats to the bit.

Frames: every vehicle's position in the one NED frame (``map``) [m]. A vehicle lost (its
simulation diverged, or ``lose`` says when) is reported; its modem falls silent, the others drop
it after ``neighbour_timeout_s`` and go on.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from infante_core.errors import InfanteError
from infante_core.frames import wrap_angle
from infante_core.samples import OdometrySample

from infante_control.coordination.consensus import CoordinationSettings, Coordinator, graph_neighbours
from infante_sim.acoustic import AcousticChannel, ChannelSettings

#: The formations :func:`formation_vehicles` builds.
FORMATIONS = ("parallel_lawnmower", "in_line_circle", "concentric_circles", "triangle_line")
#: The guidance period, and the autopilots' [s].
PERIOD_S = 0.1


class FleetConfigError(InfanteError, ValueError):
    """A fleet scenario that cannot be flown; the message names the field and the value."""


@dataclasses.dataclass(frozen=True)
class FleetVehicle:
    """One member: its path (a guidance section), where it starts (NED [m], heading [rad]), and its place.

    ``scale`` the length of its path per metre of the formation's reference (a circle of radius R
    against the reference radius R0: R / R0), ``offset_m`` its place along the reference [m]
    (gamma_i = (s_i - offset_m) / scale).
    """

    guidance: Mapping
    north_m: float
    east_m: float
    heading_rad: float
    scale: float = 1.0
    offset_m: float = 0.0


@dataclasses.dataclass(frozen=True)
class FleetScenario:
    """A formation run: the vehicles, the communication graph, the consensus and the channel."""

    name: str
    vehicles: tuple[FleetVehicle, ...]
    duration_s: float = 600.0
    controller: str = "gs"
    depth_m: float = 15.0
    speed_mps: float = 2.0
    graph: str = "line"
    coordination: CoordinationSettings = CoordinationSettings()
    channel: ChannelSettings = ChannelSettings()
    lose: Mapping = dataclasses.field(default_factory=dict)  # vehicle -> the sim time it is lost at [s]
    noise: Mapping = dataclasses.field(default_factory=dict)  # the plants' sensor noise (NoiseConfig's fields)
    seed: int = 0

    def __post_init__(self) -> None:
        if not 2 <= len(self.vehicles) <= 8:
            raise FleetConfigError(f"a fleet has 2..8 vehicles, got {len(self.vehicles)}")
        if self.controller not in ("mpc", "gs"):
            raise FleetConfigError(f"fleet controller = {self.controller!r} is not 'mpc' or 'gs'")
        if not (math.isfinite(self.duration_s) and 1.0 <= self.duration_s <= 1e5):
            raise FleetConfigError(f"fleet duration_s = {self.duration_s!r} s is outside [1, 1e5] s")
        for k, t in self.lose.items():
            if not (isinstance(k, int) and 0 <= k < len(self.vehicles)) or not (math.isfinite(t) and t >= 0):
                raise FleetConfigError(f"fleet lose: vehicle {k!r} at {t!r} s is not a member at a time >= 0")
        graph_neighbours(self.graph, len(self.vehicles))  # the graph's name checked


def formation_vehicles(kind: str, n: int = 3, spacing_m: float = 50.0, along_spread_m: float = 0.0,
                       leg_length_m: float = 300.0, legs: int = 4, radius_m: float = 100.0,
                       fillet_radius_m: float = 50.0) -> tuple[FleetVehicle, ...]:
    """The vehicles of a formation of ``n``, ``spacing_m`` [m] apart, starting ``along_spread_m`` [m] apart along-track.

    ``parallel_lawnmower``: each vehicle its own lawnmower, the same shape shifted ``spacing_m`` to
    the east, its legs ``n * spacing_m`` apart, so that the fleet sweeps legs ``spacing_m`` apart;
    vehicle k starts ``k * along_spread_m`` behind the start. ``in_line_circle``: one circle of
    ``radius_m``, the vehicles ``spacing_m`` apart along it. ``concentric_circles``: circles
    ``spacing_m`` apart in radius, abreast (scale R / R0). ``triangle_line``: a straight line north,
    a leader and the others in echelon ``spacing_m`` behind and to either side.
    """
    if kind not in FORMATIONS:
        raise FleetConfigError(f"formation = {kind!r} is not one of {FORMATIONS}")
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 8:
        raise FleetConfigError(f"formation vehicles = {n!r} is outside 2..8")
    for name, value, low in (("spacing_m", spacing_m, 5.0), ("along_spread_m", along_spread_m, 0.0)):
        if not (math.isfinite(value) and low <= value <= 1e4):
            raise FleetConfigError(f"formation {name} = {value!r} m is outside [{low:g}, 1e4] m")
    out = []
    for k in range(n):
        behind = k * along_spread_m
        if kind == "parallel_lawnmower":
            g = {"path": "lawnmower", "lawnmower_start_north_m": 0.0, "lawnmower_start_east_m": k * spacing_m,
                 "lawnmower_heading_rad": 0.0, "lawnmower_leg_length_m": leg_length_m,
                 "lawnmower_spacing_m": n * spacing_m, "lawnmower_legs": legs, "lawnmower_turn_right": True,
                 "fillet_radius_m": fillet_radius_m}
            out.append(FleetVehicle(g, -behind, k * spacing_m, 0.0))
        elif kind == "in_line_circle":
            g = {"path": "circle", "circle_center_north_m": 0.0, "circle_center_east_m": radius_m,
                 "circle_radius_m": radius_m, "circle_clockwise": True}
            # on the circle, k * spacing_m (+ the spread) behind the first, heading along it
            arc = -(k * spacing_m + behind) / radius_m
            bearing = math.pi + arc  # clockwise: the start (0, 0) is at bearing pi from the centre
            out.append(FleetVehicle(g, radius_m * math.cos(bearing), radius_m + radius_m * math.sin(bearing),
                                    wrap_angle(bearing + math.pi / 2), 1.0, -k * spacing_m))
        elif kind == "concentric_circles":
            r = radius_m + k * spacing_m
            g = {"path": "circle", "circle_center_north_m": 0.0, "circle_center_east_m": radius_m,
                 "circle_radius_m": r, "circle_clockwise": True}
            arc = -behind / r
            bearing = math.pi + arc
            out.append(FleetVehicle(g, r * math.cos(bearing), radius_m + r * math.sin(bearing),
                                    wrap_angle(bearing + math.pi / 2), r / radius_m, 0.0))
        else:  # triangle_line: the leader on the line, then echelon left and right
            rank, side = (k + 1) // 2, (1 if k % 2 else -1) if k else 0
            east = side * rank * spacing_m
            g = {"path": "waypoints", "waypoints": [0.0, east, 5000.0, east]}
            out.append(FleetVehicle(g, -rank * spacing_m - behind, east, 0.0, 1.0, -rank * spacing_m))
    return tuple(out)


@dataclasses.dataclass
class _Member:
    sim: object
    autopilot: object
    guidance: object
    coordinator: Coordinator
    vehicle: FleetVehicle
    lost_at: float | None = None
    lost_why: str = ""
    gamma: float | None = None  # the coordination parameter after the last update [m]


def gamma_of(member: _Member) -> float:
    """The member's coordination parameter [m]: its progress along its path, less its place, per reference metre."""
    g = member.guidance
    progress = g.follower.s_m if g.follower is not None else g.along_track_m
    return (progress - member.vehicle.offset_m) / member.vehicle.scale


def run_fleet(scenario: FleetScenario) -> dict:
    """Fly ``scenario``; returns the series (per vehicle and for the fleet) and the metrics.

    ``series``: t [s]; per vehicle (arrays of shape (steps, n)): gamma [m], north, east [m], the
    true cross-track error to its own path [m], the speed asked [m/s]. ``metrics``: see
    :func:`fleet_metrics`; ``lost``: {vehicle: (time, why)}; ``messages``: sent, delivered, lost per
    vehicle.
    """
    from infante_control.guidance.core import build_guidance
    from infante_missions.campaign import make_autopilot
    from infante_missions.closed_loop import autopilot_measurement, true_cross_track
    from infante_missions.scenario import load_scenario
    from infante_sim.linearize import IX, trimmed_state
    from infante_sim.params import load_parameters
    from infante_sim.simulator import NoiseConfig, SimulationDiverged, Simulator

    plant = load_parameters()
    n = len(scenario.vehicles)
    neighbours = graph_neighbours(scenario.graph, n)
    channel = AcousticChannel(scenario.channel, n, neighbours)  # undirected: who i hears also hears i
    template = load_scenario("lawnmower_follower")
    noise = NoiseConfig(**dict(scenario.noise)) if scenario.noise else None
    members = []
    for k, v in enumerate(scenario.vehicles):
        settings = dict(template.guidance, depth_m=scenario.depth_m, speed_mps=scenario.speed_mps, **v.guidance)
        settings.setdefault("guidance_law", "lyapunov")
        guidance = build_guidance(settings, plant.depth_rating)
        state = list(trimmed_state(plant, scenario.speed_mps, scenario.depth_m, v.heading_rad))
        state[IX["x"]], state[IX["y"]] = float(v.north_m), float(v.east_m)
        sim = Simulator(plant, dt=0.01, initial_state=state, noise=noise, seed=scenario.seed * 101 + k)
        autopilot = make_autopilot(scenario.controller, dataclasses.replace(template, initial=dict(
            template.initial, depth_m=scenario.depth_m, speed_mps=scenario.speed_mps)))
        members.append(_Member(sim, autopilot, guidance,
                               Coordinator(k, neighbours[k], scenario.coordination, scenario.speed_mps), v))
    steps = int(round(scenario.duration_s / PERIOD_S))
    rows = {key: np.full((steps, n), np.nan) for key in ("gamma", "north", "east", "cross_track", "speed")}
    times = np.arange(steps) * PERIOD_S
    for step in range(steps):
        t = step * PERIOD_S
        for receiver, message in channel.deliver(t):
            members[receiver].coordinator.receive(message)
        for k, m in enumerate(members):
            if m.lost_at is not None:
                continue
            if k in scenario.lose and t >= scenario.lose[k]:
                _lose(m, channel, k, t, "lost on purpose (the scenario's `lose`)")
                continue
            meas: OdometrySample = autopilot_measurement(m.sim)
            # the speed from the consensus on the last sample's gamma (the nominal one before there is one)
            speed = m.vehicle.scale * (m.coordinator.speed_reference(m.gamma, t) if m.gamma is not None
                                       else scenario.speed_mps)
            m.guidance.speed_override_mps = speed
            sp = m.guidance.update(t, meas.x, meas.y, math.atan2(meas.v, meas.u), meas.u, measurement=meas)
            gamma = m.gamma = gamma_of(m)
            command = m.autopilot.step(meas, sp)
            m.sim.apply_command((command.bow, command.stern, command.rudder, command.thrust))
            if channel.due(k, t, PERIOD_S):
                message = m.coordinator.to_send(gamma, t)
                if message is not None:
                    channel.send(k, message, t)
            rows["gamma"][step, k], rows["speed"][step, k] = gamma, speed
            rows["north"][step, k], rows["east"][step, k] = meas.x, meas.y
            s = m.sim.state
            rows["cross_track"][step, k] = true_cross_track(m.guidance.path, sp.path_leg, s[0], s[1])
            try:
                m.sim.advance(int(round(PERIOD_S / m.sim.dt)))
            except SimulationDiverged as exc:
                _lose(m, channel, k, t, f"its simulation diverged: {' '.join(str(exc).split())}")
    lost = {k: (m.lost_at, m.lost_why) for k, m in enumerate(members) if m.lost_at is not None}
    series = {"t": times, **rows}
    return {"series": series, "metrics": fleet_metrics(series, lost), "lost": lost,
            "messages": {"sent": list(channel.sent), "delivered": list(channel.delivered), "lost": list(channel.lost)},
            "scenario": scenario.name}


def _lose(member: _Member, channel: AcousticChannel, k: int, t: float, why: str) -> None:
    member.lost_at, member.lost_why = t, why
    channel.silenced.add(k)


def fleet_metrics(series: dict, lost: Mapping, band_m: float = 1.0) -> dict:
    """The formation's figures from the series.

    ``coordination_error_m`` per sample: the largest abs(gamma_i - gamma_j) among the vehicles still
    flying (the along-path distance between what the formation asks and what is flown);
    ``converged_s`` the first time after which it stays within ``band_m`` (NaN if it never does);
    ``coordination_rms_after_m`` / ``coordination_max_after_m`` after that; ``cross_track_rms_m`` the
    vehicles' true cross-track error to their own paths after convergence; ``vehicles_lost``.
    """
    t, gamma = series["t"], series["gamma"]
    alive = ~np.isnan(gamma)
    spread = np.array([np.ptp(g[a]) if a.sum() >= 2 else np.nan for g, a in zip(gamma, alive)])
    outside = np.nonzero(~(spread <= band_m))[0]
    if not len(outside):
        converged = float(t[0])
    elif outside[-1] + 1 < len(t):
        converged = float(t[outside[-1] + 1])
    else:
        converged = math.nan
    after = t >= converged if math.isfinite(converged) else np.zeros(len(t), bool)
    cross = series["cross_track"][after]
    return {"coordination_error_m": spread, "converged_s": converged,
            "coordination_rms_after_m": float(np.sqrt(np.nanmean(spread[after] ** 2))) if after.any() else math.nan,
            "coordination_max_after_m": float(np.nanmax(spread[after])) if after.any() else math.nan,
            "coordination_final_m": float(spread[-1]),
            "cross_track_rms_m": float(np.sqrt(np.nanmean(cross ** 2))) if after.any() else math.nan,
            "vehicles_lost": len(lost)}


_FLEET_KEYS = {"name", "description", "duration_s", "controller", "depth_m", "speed_mps", "formation", "graph",
               "coordination", "channel", "lose", "noise", "seed"}
_FORMATION_KEYS = {"kind", "vehicles", "spacing_m", "along_spread_m", "leg_length_m", "legs", "radius_m",
                   "fillet_radius_m"}


def fleet_from_document(doc, origin: str = "<fleet>") -> FleetScenario:
    """A fleet scenario from a parsed YAML document; raises FleetConfigError naming the field and the value."""
    from infante_control.coordination.consensus import CoordinationConfigError
    from infante_sim.acoustic import ChannelConfigError

    if not isinstance(doc, dict):
        raise FleetConfigError(f"{origin}: a fleet scenario must be a mapping, got {type(doc).__name__}")
    unknown = sorted(set(doc) - _FLEET_KEYS)
    if unknown:
        raise FleetConfigError(f"{origin}: unknown field(s) {unknown} (known: {sorted(_FLEET_KEYS)})")
    formation = doc.get("formation")
    if not isinstance(formation, dict) or "kind" not in formation:
        raise FleetConfigError(f"{origin}: formation must be a mapping with a kind (one of {FORMATIONS}), "
                               f"got {formation!r}")
    unknown = sorted(set(formation) - _FORMATION_KEYS)
    if unknown:
        raise FleetConfigError(f"{origin}: unknown field(s) {[f'formation.{u}' for u in unknown]}")
    try:
        kind = formation["kind"]
        args = {k: v for k, v in formation.items() if k != "kind"}
        n = args.pop("vehicles", 3)
        vehicles = formation_vehicles(kind, n, **args)
        coordination = CoordinationSettings(**dict(doc.get("coordination") or {}))
        channel = ChannelSettings(**dict(doc.get("channel") or {}))
        lose = {int(k): float(v) for k, v in dict(doc.get("lose") or {}).items()}
        return FleetScenario(name=str(doc.get("name", origin)), vehicles=vehicles,
                             duration_s=float(doc.get("duration_s", 600.0)), controller=doc.get("controller", "gs"),
                             depth_m=float(doc.get("depth_m", 15.0)), speed_mps=float(doc.get("speed_mps", 2.0)),
                             graph=doc.get("graph", "line"), coordination=coordination, channel=channel, lose=lose,
                             noise=dict(doc.get("noise") or {}), seed=int(doc.get("seed", 0)))
    except (CoordinationConfigError, ChannelConfigError, FleetConfigError) as exc:
        raise FleetConfigError(f"{origin}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise FleetConfigError(f"{origin}: {' '.join(str(exc).split())}") from None


def load_fleet(name_or_path: str) -> FleetScenario:
    """A fleet scenario by name (``config/fleets/<name>.yaml``) or by path to a YAML file."""
    from infante_missions.scenario import config_dir, read_named_yaml

    doc, path = read_named_yaml(name_or_path, config_dir("fleets"), "fleet scenario", FleetConfigError)
    return fleet_from_document(doc, str(path))


def vehicle_namespace(k: int) -> str:
    """The namespace of a fleet's vehicle ``k`` (0-based): ``/infante_{k+1}``."""
    return f"/infante_{k + 1}"


def vehicle_scenario(fleet: FleetScenario, k: int):
    """The single-vehicle scenario vehicle ``k`` flies: the fleet's template with its path, depth, speed and start."""
    from infante_missions.scenario import load_scenario

    template = load_scenario("lawnmower_follower")
    v = fleet.vehicles[k]
    guidance = dict(template.guidance, depth_m=fleet.depth_m, speed_mps=fleet.speed_mps, **v.guidance)
    guidance.setdefault("guidance_law", "lyapunov")
    initial = dict(template.initial, depth_m=fleet.depth_m, speed_mps=fleet.speed_mps, heading_rad=v.heading_rad)
    return dataclasses.replace(template, name=f"{fleet.name}/{vehicle_namespace(k)}", guidance=guidance,
                               initial=initial, duration_s=fleet.duration_s)


def fleet_series_from_bag(fleet: FleetScenario, bag: Path) -> dict:
    """A fleet bag's series in :func:`infante_missions.fleet.run_fleet`'s form (for :func:`fleet_metrics`).

    On the guidance's grid (every ``PERIOD_S`` of sim time): per vehicle (arrays of shape (steps, n))
    gamma [m] from its setpoint's virtual target, north and east [m] from its odometry at the
    setpoint's instant, the cross-track error to its own path [m] and the speed asked [m/s]; NaN where
    a vehicle has no setpoint (it was lost).
    """
    from infante_bag.bag_reader import load_series

    steps = int(round(fleet.duration_s / PERIOD_S)) + 1
    rows = {key: np.full((steps, len(fleet.vehicles)), np.nan)
            for key in ("gamma", "north", "east", "cross_track", "speed")}
    for k, v in enumerate(fleet.vehicles):
        s = load_series(bag, vehicle=vehicle_namespace(k))
        sp, odo = s.setpoint, s.odometry
        index = np.clip(np.round(sp["t"] / PERIOD_S).astype(int), 0, steps - 1)
        rows["gamma"][index, k] = (sp["target_s_m"] - v.offset_m) / v.scale
        rows["cross_track"][index, k] = sp["cross_track_error_m"]
        rows["speed"][index, k] = sp["target_speed_mps"]
        rows["north"][index, k] = np.interp(sp["t"], odo["t"], odo["x"])
        rows["east"][index, k] = np.interp(sp["t"], odo["t"], odo["y"])
    return {"t": np.arange(steps) * PERIOD_S, **rows}
