"""A fleet through ROS: N vehicles' stacks in one process, each in its namespace, on one clock, in lockstep.

Vehicle k (0-based) runs in ``/infante_{k+1}``: its simulator, guidance and controller nodes
(:func:`infante_missions.stack.make_nodes` with a namespace), its topics ``/infante_{k+1}/...``
and its frames ``infante_{k+1}/odom`` and ``infante_{k+1}/base_link`` under the shared ``map``.
The simulators are held to one sim time by :class:`infante_sim.fleet_lockstep.FleetLockstep`
(one simulator per vehicle, so each waits for its own controller as a single vehicle's does; one
``/clock``, the time of the vehicle furthest behind), and one recorder in the root namespace
writes every vehicle's topics to one bag (one bag per trial).

The formation is kept by a coordination node per vehicle
(:mod:`infante_control.nodes.coordination_node`: the consensus on the path parameters, the speed
it asks of its guidance's virtual target, its TDMA slot) and the acoustic channel between them
(:class:`infante_sim.acoustic.AcousticChannel`, inside the fleet's lockstep: a vehicle's
simulator takes its modem's message on ``coordination/out`` and hands what has arrived to its
coordination node on ``coordination/in``, with the arrival time), as
:mod:`infante_missions.fleet` flies it on the pure core.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from infante_control.coordination.consensus import graph_neighbours
from infante_control.nodes.coordination_node import CoordinationNode
from infante_missions.fleet import PERIOD_S, FleetScenario, vehicle_namespace, vehicle_scenario
from infante_missions.scenario import run_topics, stack_parameters
from infante_missions.stack import STALL_S, _overrides, make_nodes, share_sim_clock
from infante_missions.verdict import RunHealth, exit_code
from infante_ros import topics
from infante_ros.spin import SPIN_CHUNK_S, WallChunkSpinner, long_lived_frozen
from infante_sim.acoustic import AcousticChannel
from infante_sim.fleet_lockstep import FleetLockstep


class FleetClockNode(Node):
    """The fleet's /clock (``infante_fleet_clock``): the sim time its :class:`FleetLockstep` gives."""

    def __init__(self, **kwargs):
        super().__init__("infante_fleet_clock", **kwargs)
        from rosgraph_msgs.msg import Clock

        from infante_ros import topics
        from infante_ros.cdr_templates import CdrTemplate, raw_sender
        from infante_ros.qos import qos_from_spec

        self._send = raw_sender(self.create_publisher(Clock, "/clock", qos_from_spec(topics.CLOCK)))
        self._encode = CdrTemplate(Clock(), ("clock.sec", "clock.nanosec")).encode

    def publish(self, t: float) -> None:
        """/clock at sim time ``t`` [s]."""
        from infante_ros.cdr_templates import stamp_parts

        self._send(self._encode(*stamp_parts(t)))


@dataclasses.dataclass
class FleetResult:
    """What a fleet run did: per vehicle (by namespace) whether it flew to the end, and why not."""

    sim_time_s: float
    wall_time_s: float
    completed: bool
    stop_reason: str
    lost: dict[str, str]
    recorded: dict[str, int]
    messages: dict[str, list[int]]  # per vehicle: sent, delivered (to each receiver), lost (per receiver)
    health: dict[str, RunHealth] = dataclasses.field(default_factory=dict)  # per vehicle, as a single run's

    def exit_code(self, interrupted: bool = False) -> int:
        """The run's exit code (infante_missions.verdict): failed with a vehicle lost, degraded with one degraded."""
        worst = next((h for h in self.health.values() if h.degraded_reasons), None)
        return exit_code(self.completed, worst, interrupted)

    @property
    def real_time_factor(self) -> float:
        """Sim time over wall time [1]."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else math.nan


def run_fleet_stacks(fleet: FleetScenario, bag: Path | None, domain_id: int | None = None,
                     stall_s: float = STALL_S, timeout_s: float | None = None, rtf: float | None = None,
                     should_stop=None, progress=None, live: dict | None = None) -> FleetResult:
    """Fly ``fleet`` through ROS, every vehicle's stack in its namespace (see the module docstring).

    The bag (``bag``, None for none) holds every vehicle's topics; a vehicle lost (out of its
    envelope, its simulation diverged) is reported in ``lost`` and the others fly on. Lockstep by
    default (as fast as the machine allows, the same run every time), or paced at ``rtf`` (sim
    seconds per wall second); ``should_stop()`` ends it early, ``progress(t)`` hears the fleet's sim
    time about every second of it, ``live`` ({"port", "host"}) serves every vehicle to Foxglove.
    """
    from rclpy.experimental import EventsExecutor

    from infante_bag.recorder_node import RecorderNode

    context = Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    spinner = EventsExecutor(context=context)
    nodes: list = []
    recorder = None
    paced = {"mode": "paced", "real_time_factor": float(rtf)} if rtf is not None else {}
    try:
        clock = FleetClockNode(context=context)  # the fleet's one /clock
        nodes.append(clock)
        n = len(fleet.vehicles)
        neighbours = graph_neighbours(fleet.graph, n)
        channel = AcousticChannel(fleet.channel, n, neighbours)
        lockstep = FleetLockstep(clock.publish, channel)
        sims, controllers = [], []
        # what every vehicle publishes, and its coordination: what the recorder and the live view take
        template = vehicle_scenario(fleet, 0)
        names = run_topics(template, fleet.controller) + [
            spec.name for spec in (topics.COORDINATION_OUT, topics.COORDINATION_IN, topics.FORMATION_SPEED)]
        vehicles = [vehicle_namespace(k) for k in range(n)]
        for k in range(len(fleet.vehicles)):
            scenario = vehicle_scenario(fleet, k)
            v = fleet.vehicles[k]
            vehicle_nodes = make_nodes(scenario, fleet.controller, None, context,
                                       sim_overrides={**paced, "initial_north_m": float(v.north_m),
                                                      "initial_east_m": float(v.east_m),
                                                      "wait_for_subscribers": 2 + (bag is not None),
                                                      "lost_at_s": float(fleet.lose.get(k, 0.0))},
                                       namespace=vehicle_namespace(k), fleet=lockstep,
                                       guidance_overrides={"formation_speed_input": True})
            c = fleet.coordination
            vehicle_nodes["coordination"] = CoordinationNode(
                context=context, namespace=vehicle_namespace(k), parameter_overrides=_overrides({
                    "use_sim_time": True, "vehicle_index": k, "neighbours": ",".join(map(str, neighbours[k])),
                    "scale": float(v.scale), "offset_m": float(v.offset_m),
                    "formation_speed_mps": float(fleet.speed_mps), "period_s": PERIOD_S,
                    "frame_s": float(fleet.channel.frame_s), "slot_offset_s": float(channel.slot_offset(k)),
                    "gain_per_s": c.gain_per_s, "max_correction_mps": c.max_correction_mps,
                    "event_triggered": c.event_triggered, "event_threshold_m": c.event_threshold_m,
                    "max_silence_s": c.max_silence_s, "neighbour_timeout_s": c.neighbour_timeout_s}))
            lockstep.join(vehicle_nodes["sim"])
            sims.append(vehicle_nodes["sim"])
            controllers.append(vehicle_nodes["controller"])
            nodes += list(vehicle_nodes.values())
        if bag is not None:
            plan = dict(stack_parameters(template, fleet.controller, str(bag))["recorder"], topics=names,
                        vehicles=vehicles)
            from rclpy.parameter import Parameter

            recorder = RecorderNode(context=context, parameter_overrides=[Parameter("use_sim_time", value=True)]
                                    + _overrides(plan))
            nodes.append(recorder)
        if live is not None:
            from infante_bag.live_view import LiveViewNode

            nodes.append(LiveViewNode(context=context, parameter_overrides=_overrides({
                "use_sim_time": True, "topics": names, "host": live["host"], "port": live["port"],
                "vehicles": vehicles})))
        share_sim_clock(nodes)
        for node in nodes:
            spinner.add_node(node)

        chunks = WallChunkSpinner(spinner, sims[0], SPIN_CHUNK_S)
        deadline = time.monotonic() + timeout_s if timeout_s else math.inf
        progress_at, progress_time, stop_reason, last_report = time.monotonic(), -1.0, "", 0.0
        wall_start = time.perf_counter()
        with long_lived_frozen():
            while not all(s.finished for s in sims):
                now = time.monotonic()
                fleet_time = min(s.sim.time for s in sims if not s.finished) if any(
                    not s.finished for s in sims) else max(s.sim.time for s in sims)
                if fleet_time > progress_time:
                    progress_at, progress_time = now, fleet_time
                elif now - progress_at > stall_s:
                    stop_reason = f"stalled: the fleet's sim time stayed at {fleet_time:.2f} s for {stall_s:g} s"
                    break
                if now >= deadline:
                    stop_reason = f"wall deadline of {timeout_s:.0f} s reached at sim time {fleet_time:.2f} s"
                    break
                interference = next((s.interference for s in sims if s.interference), "")
                if interference:
                    stop_reason = interference
                    break
                if recorder is not None and recorder.failure:
                    stop_reason = f"the recorder stopped: {recorder.failure}"
                    break
                if should_stop is not None and should_stop():
                    stop_reason = f"stopped on request at sim time {fleet_time:.2f} s"
                    break
                chunks.spin_chunk()
                if progress is not None and fleet_time - last_report >= 1.0:
                    last_report = fleet_time
                    progress(fleet_time)
        wall = time.perf_counter() - wall_start
        chunks.close()
        end = time.monotonic() + 0.5
        while time.monotonic() < end:  # the last commands reach the recorder
            spinner.spin_once(timeout_sec=0.02)
        lost = {vehicle_namespace(k): s.lost or s.diverged for k, s in enumerate(sims) if s.lost or s.diverged}
        messages = {"sent": list(channel.sent), "delivered": list(channel.delivered), "lost": list(channel.lost)}
        health = {vehicle_namespace(k): RunHealth.from_counts(s.status(), c.status() if hasattr(c, "status") else {})
                  for k, (s, c) in enumerate(zip(sims, controllers))}
        return FleetResult(sim_time_s=max(s.sim.time for s in sims), wall_time_s=wall, messages=messages, health=health,
                           completed=not (stop_reason or lost), stop_reason=stop_reason or "; ".join(
                               f"{ns}: {why}" for ns, why in lost.items()), lost=lost,
                           recorded=dict(recorder.received) if recorder is not None else {})
    finally:
        if recorder is not None:
            recorder.close()
        for node in nodes:
            if hasattr(node, "close") and node is not recorder:  # the live view stops serving
                node.close()
        spinner.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
