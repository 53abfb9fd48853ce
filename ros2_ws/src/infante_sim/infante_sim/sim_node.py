"""The INFANTE simulator node: owns /clock, publishes odometry and depth, takes fin commands.

Modes
-----
lockstep
    After publishing the state at time t, the node waits for the command stamped t whenever
    t is a multiple of ``command_period_s`` (the controller's sample time), then advances
    one step. Between sample instants it advances without waiting, in one burst (at most
    ``MAX_BURST`` steps per callback; a free run continues from a re-armed timer), so every
    subscriber's queue must hold one command period of samples (SENSOR_QOS depth 20 holds
    20 steps). Works with every rclpy executor, EventsExecutor included (which has no guard
    conditions).
    Deterministic and as fast as the slowest participant. If no command arrives within
    ``lockstep_hold_s`` of wall time, it advances with the held command and counts a miss.
paced
    A wall-clock timer advances one step every ``dt_s / real_time_factor`` seconds.

Topics: publishes ``/clock`` (rosgraph_msgs/Clock, best effort, depth 1),
``/infante/odometry`` (nav_msgs/Odometry, ENU/FLU), ``/infante/depth``
(infante_msgs/DepthStamped), ``/infante/water_velocity`` (geometry_msgs/TwistStamped, body FLU:
the speed log's velocity through the water, at the command period), ``/tf`` (``odom`` ->
``base_link`` with every odometry sample), ``/tf_static`` (``base_link`` -> ``base_link_frd``,
``odom`` -> ``odom_ned``, transient local), ``/infante/actuator_state`` (actual fin positions
and thrust), ``/infante/vehicle_marker`` (the hull with its fins, a visualization_msgs/Marker
locked to ``base_link``; transient local, at start and every ``VEHICLE_MARKER_PERIOD_S`` of sim
time, so a viewer that seeks in a bag finds it);
subscribes ``/infante/actuator_command``. Service ``/infante/reset`` only with ``allow_reset``
(a reset never moves sim time back: the run goes on from the new state at the same time).

The run's verdict: the vehicle's envelope is checked at every step (above the surface by more
than ``envelope_above_surface_m``, pitch beyond ``envelope_max_pitch_rad``, deeper than the
plant's depth rating, no command applied for ``envelope_silent_s`` of sim time); a breach stops
the simulation (``lost`` names it; exit 3). The graph is checked every ``GRAPH_CHECK_PERIOD_S``
of wall time: a second publisher on any topic that has one owner (the simulator's own, the
command, the setpoint) or a second INFANTE stack stops it too (``interference``; exit 3).
Parameters are read-only while it runs.
"""

from __future__ import annotations

import math
import sys
import time as wall

from geometry_msgs.msg import TwistStamped
from infante_core.errors import InputError
from infante_core.ranges import CURRENT_HORIZONTAL_MPS, CURRENT_VERTICAL_MPS, DEPTH_M, HEADING_RAD, SPEED_MPS
from infante_core.samples import ActuatorSample
from infante_core.stamps import MAX_LEAD_S, RefusalLog
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker

from infante_msgs.msg import ActuatorCommand, DepthStamped
from infante_msgs.srv import ResetSimulation
from infante_ros import topics
from infante_ros.conversions import (
    command_from_ros,
    command_to_ros,
    depth_to_ros,
    odometry_to_ros,
    static_transforms,
    time_from_ros,
    time_to_ros,
    transform_from_odometry,
    vehicle_marker_to_ros,
    water_velocity_to_ros,
)
from infante_ros.discovery import SECOND_STACK, graph_interference
from infante_ros.parameters import flag, guard_parameters, load_from_parameter, text
from infante_ros.parameters import float_range as _float
from infante_ros.parameters import int_range as _int
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_sim.envelope import Envelope
from infante_sim.params import load_parameters
from infante_sim.simulator import CurrentConfig, NoiseConfig, SimulationDiverged, Simulator
from infante_sim.vehicle_mesh import vehicle_triangles

CLOCK_QOS = qos_from_spec(topics.CLOCK)
SENSOR_QOS = qos_from_spec(topics.ODOMETRY)
COMMAND_QOS = qos_from_spec(topics.ACTUATOR_COMMAND)

MAX_BURST = 200
#: Sim time between two publications of the vehicle's marker [s].
VEHICLE_MARKER_PERIOD_S = 30.0
#: Paced mode: how old [s of sim time] a command's stamp may be (a controller answers the odometry
#: it was given; at a high real-time factor its answer is a few steps late).
PACED_STAMP_WINDOW_S = 1.0
#: Wall time between two looks at the ROS graph for foreign publishers and a second stack [s].
GRAPH_CHECK_PERIOD_S = 0.25
#: A simulator younger than this [s of wall time] that sees a second stack is the newcomer and stops;
#: an older one stops only if the second stack is still there this long after it appeared.
STACK_GRACE_S = 5.0
TOPIC_ODOMETRY = topics.ODOMETRY.name
TOPIC_DEPTH = topics.DEPTH.name
TOPIC_COMMAND = topics.ACTUATOR_COMMAND.name
TOPIC_ACTUATOR_STATE = topics.ACTUATOR_STATE.name


class SimNode(Node):
    """Thin ROS wrapper of :class:`infante_sim.simulator.Simulator`."""

    def __init__(self, **kwargs):
        super().__init__("infante_sim", **kwargs)
        dp = self.declare_parameter
        dp("dt_s", 0.01, _float("integration step [s]", 1e-4, 1.0))
        dp("substeps", 1, _int("RK4 substeps per step", 1, 100))
        dp("mode", "lockstep", text("'lockstep' or 'paced'"))
        dp("real_time_factor", 1.0, _float("paced mode: sim seconds per wall second", 0.01, 1000.0))
        dp("command_period_s", 0.1, _float("lockstep: wait for a command at multiples of this [s]; 0 = never",
                                           0.0, 10.0))
        dp("lockstep_hold_s", 2.0, _float("lockstep: wall time to wait for a command before stepping "
                                          "with the held one [s]", 0.01, 3600.0))
        dp("duration_s", 0.0, _float("stop advancing at this sim time [s]; 0 = run forever", 0.0, 1e7))
        dp("wait_for_subscribers", 0, _int("do not start until odometry has this many subscribers", 0, 100))
        dp("start_settle_s", 0.3, _float("wall time to let discovery settle once the subscribers are there [s]; "
                                         "a sample sent before a reader has matched the writer is lost", 0.0, 60.0))
        dp("initial_depth_m", 0.0, _float("initial depth, positive down [m] (within the depth rating)", DEPTH_M))
        dp("initial_speed_mps", 2.0, _float("initial trimmed forward speed [m/s]", SPEED_MPS))
        dp("initial_heading_rad", 0.0, _float("initial compass heading (NED yaw) [rad]", HEADING_RAD))
        dp("current_north_mps", 0.0, _float("mean ocean current, north [m/s]", CURRENT_HORIZONTAL_MPS))
        dp("current_east_mps", 0.0, _float("mean ocean current, east [m/s]", CURRENT_HORIZONTAL_MPS))
        dp("current_down_mps", 0.0, _float("mean ocean current, down [m/s]", CURRENT_VERTICAL_MPS))
        dp("current_gm_sigma_mps", 0.0, _float("Gauss-Markov current std about the mean [m/s]", 0.0, 1.0))
        dp("current_gm_time_constant_s", 60.0, _float("Gauss-Markov correlation time [s]", 0.1, 1e5))
        dp("noise_depth_std_m", 0.0, _float("depth sensor noise std [m]", 0.0, 10.0))
        dp("noise_attitude_std_rad", 0.0, _float("attitude noise std [rad]", 0.0, 1.0))
        dp("noise_rate_std_rad_s", 0.0, _float("angular rate noise std [rad/s]", 0.0, 1.0))
        dp("noise_velocity_std_mps", 0.0, _float("velocity noise std [m/s]", 0.0, 5.0))
        dp("seed", 0, _int("random seed of current and noise", 0, 2**31 - 1))
        dp("command_timeout_s", 1.0, _float("sim time without an accepted command before the safe command [s]; "
                                            "0 = hold forever", 0.0, 3600.0))
        dp("params_file", "", text("plant parameter YAML; empty = the package's"))
        dp("refuse_interference", True, flag("stop when another stack or a second publisher of one of the stack's "
                                             "single-publisher topics is on the domain"))
        dp("allow_reset", False, flag("offer the /infante/reset service (anyone on the domain can call it)"))
        dp("envelope_max_pitch_rad", 1.0, _float("the run is lost beyond this pitch magnitude [rad]", 0.1, 1.6))
        dp("envelope_above_surface_m", 1.0, _float("the run is lost this far above the surface (depth < -this) [m]",
                                                   0.0, 100.0))
        dp("envelope_silent_s", 3.0, _float("the run is lost after this much sim time without an applied command "
                                            "[s]; 0 = never", 0.0, 3600.0))

        gp = self.get_parameter
        self.mode = gp("mode").value
        if self.mode not in ("lockstep", "paced"):
            raise InputError(f"parameter 'mode' must be 'lockstep' or 'paced', got {self.mode!r}")
        params = load_from_parameter(self, "params_file", load_parameters)
        self.sim = Simulator(
            params, dt=gp("dt_s").value, substeps=gp("substeps").value,
            initial_speed=gp("initial_speed_mps").value, initial_depth=gp("initial_depth_m").value,
            initial_heading=gp("initial_heading_rad").value,
            current=CurrentConfig((gp("current_north_mps").value, gp("current_east_mps").value,
                                   gp("current_down_mps").value),
                                  gp("current_gm_sigma_mps").value, gp("current_gm_time_constant_s").value),
            noise=NoiseConfig(depth_m=gp("noise_depth_std_m").value, attitude_rad=gp("noise_attitude_std_rad").value,
                              rate_rad_s=gp("noise_rate_std_rad_s").value,
                              velocity_mps=gp("noise_velocity_std_mps").value),
            seed=gp("seed").value, command_timeout=gp("command_timeout_s").value)
        self.plant_hash = params.hash()
        self.command_period = gp("command_period_s").value
        self.hold = gp("lockstep_hold_s").value
        self.duration = gp("duration_s").value
        self.wait_for_subscribers = gp("wait_for_subscribers").value
        self.start_settle = gp("start_settle_s").value
        self._ready_since: float | None = None

        self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.pub_odom = self.create_publisher(Odometry, TOPIC_ODOMETRY, SENSOR_QOS)
        self.pub_depth = self.create_publisher(DepthStamped, TOPIC_DEPTH, SENSOR_QOS)
        self.pub_water = self.create_publisher(TwistStamped, topics.WATER_VELOCITY.name, SENSOR_QOS)
        self.pub_tf = self.create_publisher(TFMessage, topics.TF.name, qos_from_spec(topics.TF))
        self.pub_tf_static = self.create_publisher(TFMessage, topics.TF_STATIC.name, qos_from_spec(topics.TF_STATIC))
        self.pub_tf_static.publish(static_transforms(0.0))
        self.pub_marker = self.create_publisher(Marker, topics.VEHICLE_MARKER.name,
                                                qos_from_spec(topics.VEHICLE_MARKER))
        self._hull = vehicle_triangles(self.sim.params)
        self._next_marker_s = 0.0
        self.pub_actuators = self.create_publisher(ActuatorCommand, TOPIC_ACTUATOR_STATE, SENSOR_QOS)
        self._messages = {"clock": Clock(), "odometry": Odometry(), "tf": transform_from_odometry(Odometry()),
                          "depth": DepthStamped(), "actuators": ActuatorCommand()}
        self.create_subscription(ActuatorCommand, TOPIC_COMMAND, self._on_command, COMMAND_QOS)
        if gp("allow_reset").value:
            self.create_service(ResetSimulation, "/infante/reset", self._on_reset)
        self.envelope = Envelope(gp("envelope_max_pitch_rad").value, gp("envelope_above_surface_m").value,
                                 params.depth_rating, gp("envelope_silent_s").value)
        self.lost = ""  # why the vehicle left its envelope (empty while it is inside)

        self.started = False
        self.finished = False
        self.diverged: str = ""
        self.waiting_for: float | None = None
        self._wait_started = 0.0
        self.missed_commands = 0
        self.applied_commands = 0
        self.dropped_commands = 0  # stamped for another instant (stale, foreign, far future): never applied
        self._refusal_log = RefusalLog(self.get_logger().warning)
        self._continue = self.create_timer(1e-4, self._on_continue)
        self._continue.cancel()
        self._watchdog = self.create_timer(0.05, self._on_watchdog)
        self.interference = ""
        self._born = wall.monotonic()
        self._second_stack_since: float | None = None
        if gp("refuse_interference").value:
            self.create_timer(GRAPH_CHECK_PERIOD_S, self._check_interference)  # wall time (no sim time here)
        if self.mode == "paced":
            self.create_timer(self.sim.dt / gp("real_time_factor").value, self._on_paced_timer)
        self.get_logger().info(f"INFANTE simulator ready: mode={self.mode}, dt={self.sim.dt} s, "
                               f"plant hash {self.plant_hash}")
        guard_parameters(self)

    # ------------------------------------------------------------------ publishing
    def _publish_state(self) -> None:
        meas = self.sim.measure()
        out = self._messages  # filled in place each step (rclpy serializes in publish(): nothing keeps them)
        clock = out["clock"]
        clock.clock = time_to_ros(meas.time)
        self.pub_clock.publish(clock)
        odometry = odometry_to_ros(meas.odometry(), out["odometry"])
        self.pub_odom.publish(odometry)
        self.pub_tf.publish(transform_from_odometry(odometry, out["tf"]))
        self.pub_depth.publish(depth_to_ros(meas.depth_sample(), out["depth"]))
        if self._speed_log_due():
            self.pub_water.publish(water_velocity_to_ros(meas.water_velocity()))
        self.pub_actuators.publish(command_to_ros(ActuatorSample(meas.time, *meas.actuators, source="sim_actual"),
                                                  out["actuators"]))
        due = self._next_marker_s - 1e-9
        if not due - VEHICLE_MARKER_PERIOD_S < meas.time < due:  # due, or time went back (a reset)
            self.pub_marker.publish(vehicle_marker_to_ros(clock.clock, self._hull))
            self._next_marker_s = meas.time + VEHICLE_MARKER_PERIOD_S

    def _speed_log_due(self) -> bool:
        """Whether the speed log reports now: at the command period (10 Hz by default; 0.1 s without one).

        That is when the controllers read it; a DVL water track gives 1-10 Hz.
        """
        period = self.command_period if self.command_period > 0 else 0.1
        k = self.sim.time / period
        return abs(k - round(k)) < 1e-6

    def _command_due(self) -> bool:
        if self.command_period <= 0:
            return False
        k = self.sim.time / self.command_period
        return abs(k - round(k)) < 1e-6

    def _after_publish(self) -> None:
        if self.duration > 0 and self.sim.time >= self.duration - 1e-9:
            self.finished = True
            return
        if self.mode != "lockstep":
            return
        if self._command_due():
            self.waiting_for = self.sim.time
            self._wait_started = wall.monotonic()

    # ------------------------------------------------------------------ stepping
    def _blocked(self) -> bool:
        return self.finished or bool(self.diverged) or self.waiting_for is not None

    def _step_once(self) -> None:
        try:
            self.sim.step()
        except SimulationDiverged as exc:
            self.diverged = str(exc)
            self.finished = True
            self.get_logger().error(str(exc))
            return
        self._publish_state()
        breach = self.envelope.breach(self.sim.time, self.sim.depth, self.sim.pitch, self.sim.last_command_time)
        if breach and not self.lost:
            self.lost = breach
            self.finished = True
            self.get_logger().error(f"vehicle lost: {breach}; the run has failed")
            return
        self._after_publish()

    def _advance(self) -> None:
        """Lockstep: step until the next command instant (or MAX_BURST steps)."""
        steps = 0
        while not self._blocked() and steps < MAX_BURST:
            self._step_once()
            steps += 1
        if not self._blocked():
            self._continue.reset()

    def _on_continue(self) -> None:
        self._continue.cancel()
        self._advance()

    def _on_paced_timer(self) -> None:
        if self.started and not self.finished and not self.diverged:
            self._step_once()

    def _start(self) -> None:
        self.started = True
        self._publish_state()
        self._after_publish()
        if self.mode == "lockstep":
            self._advance()

    def _check_interference(self) -> None:
        if self.interference or self.finished:
            return
        reason = graph_interference(self)
        now = wall.monotonic()
        if reason.startswith(SECOND_STACK) and now - self._born > STACK_GRACE_S:
            # an established run that sees its names twice: the newcomer refuses itself within its own
            # first STACK_GRACE_S; only a second stack that stays is a reason to stop this one
            self._second_stack_since = self._second_stack_since or now
            if now - self._second_stack_since < STACK_GRACE_S:
                return
        elif not reason:
            self._second_stack_since = None
            return
        self.interference = reason
        self.finished = True
        self.get_logger().error(f"{self.interference}; the simulation stopped")

    def _on_watchdog(self) -> None:
        if not self.started:
            if self.pub_odom.get_subscription_count() < self.wait_for_subscribers:
                self._ready_since = None
            elif self._ready_since is None:
                self._ready_since = wall.monotonic()
            if self._ready_since is not None and wall.monotonic() - self._ready_since >= self.start_settle:
                self._start()
            return
        if self.waiting_for is not None and wall.monotonic() - self._wait_started > self.hold:
            self.missed_commands += 1
            self.get_logger().warning(
                f"no command for t = {self.waiting_for:.3f} s within {self.hold} s wall; "
                f"stepping with the held command (missed {self.missed_commands})")
            self.waiting_for = None
            self._advance()

    # ------------------------------------------------------------------ inputs
    def _command_refusal(self, stamp: float) -> str | None:
        """Why a command with this stamp [s] is not for now (None when it is).

        Lockstep: only the command stamped with the instant the simulator waits for. Paced: a
        stamp within the last PACED_STAMP_WINDOW_S of sim time and at most MAX_LEAD_S ahead.
        """
        now = self.sim.time
        if not math.isfinite(stamp):
            return f"stamp {stamp!r} is not a valid sim time"
        if self.mode == "lockstep":
            if self.waiting_for is None:
                return f"stamped {stamp:.3f} s while no command is awaited (sim time {now:.3f} s)"
            if abs(stamp - self.waiting_for) > 1e-6:
                return f"stamped {stamp:.3f} s, not for the awaited instant {self.waiting_for:.3f} s"
            return None
        if stamp > now + MAX_LEAD_S or stamp < now - PACED_STAMP_WINDOW_S:
            return (f"stamped {stamp:.3f} s, outside [{now - PACED_STAMP_WINDOW_S:.3f}, {now + MAX_LEAD_S:.3f}] s "
                    f"around the sim time")
        return None

    def _on_command(self, msg: ActuatorCommand) -> None:
        stamp = time_from_ros(msg.header.stamp)
        refusal = self._command_refusal(stamp)
        if refusal is not None:
            self.dropped_commands += 1
            if not self.finished:  # after the end, the last answer is expected
                self._refusal_log(f"dropped command from '{msg.source}': {refusal} "
                                  f"(dropped {self.dropped_commands})")
            return
        check = self.sim.apply_command(command_from_ros(msg).values)
        if not check.accepted:
            self._refusal_log(f"rejected command from '{msg.source}': {check.reason} "
                              f"(rejected {self.sim.rejected_commands}; holding the last valid one)")
            return
        self.applied_commands += 1
        if any(check.saturated):
            self._refusal_log(f"command from '{msg.source}' saturated at the limits {check.saturated}")
        if self.waiting_for is not None and stamp >= self.waiting_for - 1e-6:
            self.waiting_for = None
            self._advance()

    def _on_reset(self, request: ResetSimulation.Request, response: ResetSimulation.Response):
        try:
            self.sim.reset(None, request.surge_speed_mps, request.depth_m, request.heading_rad, keep_time=True)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            return response
        self.finished = False
        self.diverged = ""
        self.waiting_for = None
        if self.started:
            self._publish_state()
            self._after_publish()
            if self.mode == "lockstep":
                self._advance()
        response.success, response.message = True, f"reset to depth {request.depth_m} m"
        return response


def main(args=None) -> int:
    """Run the simulator until its duration is reached, Ctrl-C or SIGTERM (exit 1 if it diverged)."""
    return spin_node(SimNode, args, until=lambda node: node.finished,
                     exit_code=lambda node: 1 if node.diverged else 3 if node.interference or node.lost else 0)


if __name__ == "__main__":
    sys.exit(main())
