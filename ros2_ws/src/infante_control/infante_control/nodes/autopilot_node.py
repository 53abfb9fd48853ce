"""What the MPC and gain-scheduled nodes share: a thin ROS shell around an autopilot core.

Timing: at every odometry sample that reaches the next control instant (multiples of the
autopilot's sample time, sim time) the node steps the autopilot and publishes the command
stamped with that instant, so the simulator in lockstep can wait for it. Depth comes from
the depth sensor topic (it carries the sensor's noise), the speed through the water (the
scheduling variable of both controllers) from the speed log, the rest from odometry. With
``wait_for_setpoint`` (lockstep), the step waits until the depth sample and the guidance
setpoint stamped with the same instant have arrived, whichever comes last.

Input hygiene: a malformed or non-finite odometry or setpoint is rejected and counted
(``rejected_inputs`` in the status); an out-of-order or repeated stamp is ignored (counted);
the last valid setpoint is kept. Measured fins are data, not truth: a deflection beyond the
fin limit, a thrust outside the thruster's range or a fin that moved faster than its rate
limit allows since the last accepted sample is refused (counted, logged); while the graph
shows a second publisher on the actuator-state topic (the simulator is its only one) the
measured fins are not used at all and the publishers are named. Every command leaves within
the fin and thrust limits, whatever the core returned. Refusals are logged through one token
bucket per node.

Fresh data: the sensor subscriptions keep only the newest sample (depth 1): a node that falls
behind acts on the newest sample, not on a queue of old ones. A step whose measurement is
older than one control period on the node's clock is late: counted (``late_steps``) and its
age reported (``input_age_s``) in the status. Odometry loss: a sim-time timer checks that odometry arrived
within ``odometry_timeout_s``; if not, the node publishes the safe command (thrust off,
planes nose-up: the same as the simulator's) with mode "safe" and the reason, and resumes
tracking on the next valid sample. No command with a non-finite value is ever published.
"""

from __future__ import annotations

import copy
import functools
import math

from geometry_msgs.msg import TwistStamped
from infante_core.ranges import DEPTH_M, SPEED_MPS
from infante_core.samples import ActuatorSample, DepthSample, OdometrySample, WaterVelocitySample
from infante_core.stamps import RefusalLog, StampGate
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from infante_control.common.autopilot import (
    Command,
    MeasurementError,
    SetpointError,
    actuator_implausibility,
    clamp_command,
    validate_setpoint,
)
from infante_control.common.sampling import SampleClock
from infante_msgs.msg import ActuatorCommand, ControllerStatus, DepthStamped, GuidanceSetpoint
from infante_ros import topics
from infante_ros.cdr_inputs import (
    CdrError,
    command_from_cdr,
    depth_from_cdr,
    odometry_from_cdr,
    water_velocity_from_cdr,
)
from infante_ros.control_messages import command_encoder, command_message, status_encoder, status_message
from infante_ros.conversions import OdometryError, time_from_ros
from infante_ros.discovery import publisher_names
from infante_ros.parameters import flag, float_range, guard_parameters, text
from infante_ros.publisher_guard import PublisherGuard, refresh_sim_clock
from infante_ros.qos import qos_from_spec
from infante_ros.status_file import write_status_file
from infante_ros.vehicle import topic_name, vehicle_of
from infante_sim.simulator import SAFE_COMMAND

#: How far above the surface a depth reading may be (waves, a sensor offset) before it is refused [m].
SURFACE_MARGIN_M = 5.0
#: Largest disagreement [m] between the depth sensor and the navigation solution's depth before the
#: reading is refused (or six of the sensor's own standard deviations, when larger): a 10 999 m
#: reading at 10 m is not noise.
DEPTH_AGREEMENT_M = 2.0
#: How far outside the plant family's speed range a speed-log reading may be before it is refused
#: [m/s] (the schedule clips to its range; a reading of 40 m/s is a broken sensor, not a speed).
WATER_SPEED_MARGIN_MPS = 2.0
#: Wall time between two looks at the graph for a second publisher of the measured fins [s].
GRAPH_CHECK_PERIOD_S = 0.25
#: Oldest a path follower's rudder and thrust may be and still be flown [s] (five guidance periods);
#: beyond it the setpoint's heading and speed are flown by the controller's own loops.
STALE_DIRECT_S = 0.5


def warm_up(core) -> None:
    """Step ``core`` once on a level sample at 10 m, 2 m/s, with a setpoint to hold them (then drop it)."""
    meas = OdometrySample(0.0, 0.0, 0.0, 10.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0)
    setpoint = GuidanceSetpoint(depth_m=10.0, pitch_rad=0.0, heading_rad=0.0, yaw_rate_ff_rad_s=0.0,
                                surge_speed_mps=2.0)
    core.step(meas, setpoint, ActuatorSample(0.0, 0.0, 0.0, 0.0, 141.6, "warm-up"))


class AutopilotNode(Node):
    """The ROS shell shared by the MPC and gain-scheduled nodes.

    ``make_autopilot(node)`` declares the controller's own parameters and returns a builder of the
    core (a call gives a new object with ``name``, ``sample_time_s``, ``params`` and ``step(meas,
    setpoint)``). A first core is stepped once on a nominal sample and dropped before the node
    subscribes to anything (:func:`warm_up`): its compiled kernels are loaded from numba's cache
    then, so the first instant of the run is not answered a second late (the simulator starts
    once its readers are there).
    """

    def __init__(self, node_name: str, make_autopilot, **kwargs):
        super().__init__(node_name, **kwargs)
        # its vehicle: the default one (/infante/...) in the root namespace, else its namespace's (/infante_1/...)
        self.vehicle = vehicle_of(self)
        self._name = functools.partial(topic_name, vehicle=self.vehicle)  # a topic spec's name for this vehicle
        self.declare_parameter("wait_for_setpoint", True, flag(
            "step only once the setpoint stamped with the same instant has arrived (lockstep)"))
        self.declare_parameter("odometry_timeout_s", 0.5, float_range(
            "sim time without valid odometry before the safe command [s]", 0.01, 60.0))
        self.declare_parameter("status_file", "", text(
            "a JSON file kept with the node's counts (every second of wall time and at the end; empty: none)"))
        build = make_autopilot(self)
        warm_up(build())
        self.autopilot = build()
        self.wait_for_setpoint = self.get_parameter("wait_for_setpoint").value
        self.odometry_timeout = self.get_parameter("odometry_timeout_s").value
        self.clock_ = SampleClock(self.autopilot.sample_time_s)
        self.setpoint: GuidanceSetpoint | None = None
        self.setpoint_time = -math.inf
        self._direct_stale = False  # the follower's rudder and thrust are too old to fly (see _setpoint_for)
        self.depth: DepthSample | None = None  # the depth sensor's latest reading
        self.actuators: ActuatorSample | None = None  # the measured fin positions: what the plant got
        self.water: WaterVelocitySample | None = None  # the speed log's latest reading
        self.pending: OdometrySample | None = None
        self.last_odometry_time: float | None = None
        self.rejected_inputs = 0
        self.refused_ahead = 0  # samples refused for a stamp ahead of the clock (or not a sim time)
        self.clock_refreshed = 0  # /clock messages taken ahead of the executor's turn, to judge a stamp
        self.late_steps = 0
        self.steps = 0  # control steps taken (commands published from the core)
        self.safe_commands = 0  # commands published in the safe mode (odometry lost, the core refused or failed)
        self.input_age_s = 0.0
        self.fins_trusted = True  # False while a second publisher is on the actuator-state topic
        self._refusal_log = RefusalLog(self.get_logger().warning)
        self._heard = {what: -math.inf for what in ("setpoint", "depth", "actuator state", "water velocity")}
        self._gates = {what: StampGate(what) for what in ("odometry", "setpoint", "depth", "actuator state",
                                                               "water velocity")}
        self.safe = False
        self.fault = ""
        self._command_cdr, self._status_cdr = command_encoder(self.vehicle), status_encoder(self.vehicle)
        self.pub_command = self.create_publisher(ActuatorCommand, self._name(topics.ACTUATOR_COMMAND),
                                                 qos_from_spec(topics.ACTUATOR_COMMAND))
        self.pub_status = self.create_publisher(ControllerStatus, self._name(topics.CONTROLLER_STATUS),
                                                qos_from_spec(topics.CONTROLLER_STATUS))
        # every input has one publisher in a run: a reader that has matched a second one is refused from the
        # intruder's first message (infante_ros.publisher_guard), and the node's run stops naming it
        self.guard = PublisherGuard(self, self._on_interference)
        self.guard.guard_clock()
        subscribe = self.guard.subscription
        # the newest sample only (depth 1): a node that falls behind skips to the present. The
        # sensors' bytes are read by infante_ros.cdr_inputs (raw): the typed path's samples, without
        # rclpy building every field of every message first
        subscribe(Odometry, self._name(topics.ODOMETRY), self._on_odometry, qos_from_spec(topics.ODOMETRY, depth=1),
                  raw=True)
        subscribe(GuidanceSetpoint, self._name(topics.SETPOINT), self._on_setpoint, qos_from_spec(topics.SETPOINT))
        subscribe(DepthStamped, self._name(topics.DEPTH), self._on_depth, qos_from_spec(topics.DEPTH, depth=1),
                  raw=True)
        subscribe(ActuatorCommand, self._name(topics.ACTUATOR_STATE), self._on_actuators,
                  qos_from_spec(topics.ACTUATOR_STATE, depth=1), raw=True)
        subscribe(TwistStamped, self._name(topics.WATER_VELOCITY), self._on_water,
                  qos_from_spec(topics.WATER_VELOCITY, depth=1), raw=True)
        self.create_timer(self.odometry_timeout / 2, self._check_odometry)
        self.status_path = self.get_parameter("status_file").value
        self._status_failed = False
        if self.status_path:
            self.create_timer(1.0, self.write_status, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.create_timer(GRAPH_CHECK_PERIOD_S, self._check_fin_publishers,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))  # wall time: the graph is not sim time
        guard_parameters(self)

    @property
    def interference(self) -> str:
        """Why the run cannot be trusted ("" while it can): a second publisher on one of this node's inputs."""
        return self.guard.interference

    def _on_interference(self, reason: str) -> None:
        self.get_logger().error(f"{reason}; this controller's run stops")

    # ------------------------------------------------------------------ inputs
    def _reject(self, what: str, reason: str) -> None:
        self.rejected_inputs += 1
        self._refusal_log(f"rejected {what}: {reason} (rejected {self.rejected_inputs})")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp_refused(self, what: str, stamp: float) -> bool:
        """True (counted in rejected_inputs, logged, rate-limited) for a stamp ahead of this node's clock.

        Before a stamp is refused as ahead, the clock is brought up to the /clock that has already
        arrived (:func:`~infante_ros.publisher_guard.refresh_sim_clock`): a sample is never judged
        against a clock older than itself for want of a turn of the executor.
        """
        gate = self._gates[what]
        if gate.refusal(stamp, self._now()) is not None and refresh_sim_clock(self):
            self.clock_refreshed += 1
        if gate.refuse(stamp, self._now(), self._refusal_log):
            self.rejected_inputs += 1
            self.refused_ahead += 1
            return True
        return False

    def _heard_at(self, what: str, stamp: float) -> bool:
        """Note that ``what`` was heard for instant ``stamp`` (False: a stamp refused, counted and logged).

        A message whose content is then refused still counts as heard: the lockstep step does not
        wait for it (it flies on the last valid one), so no single bad message can stall a node.
        """
        if not math.isfinite(stamp):
            self._reject(what, f"stamp {stamp!r} is not finite")
            return False
        if self._stamp_refused(what, stamp):
            return False
        self._heard[what] = max(self._heard[what], stamp)
        return True

    def _read(self, what: str, reader, data: bytes):
        """``reader``'s sample of the bytes ``data`` (infante_ros.cdr_inputs), or None.

        None: bytes that are no message of the topic's type, refused and counted.
        """
        try:
            return reader(data)
        except CdrError as exc:
            self._reject(what, str(exc))
            return None

    def _refuse_content(self, what: str, reason: str) -> None:
        self._reject(what, reason)
        self._try_pending()

    def _on_setpoint(self, msg: GuidanceSetpoint) -> None:
        stamp = time_from_ros(msg.header.stamp)
        if not self._heard_at("setpoint", stamp):
            return
        try:
            validate_setpoint(msg, self.autopilot.params.depth_rating)
        except SetpointError as exc:
            self._refuse_content("setpoint", str(exc))
            return
        if stamp < self.setpoint_time:
            return  # older than the one we have: out of order
        self.setpoint, self.setpoint_time = msg, stamp
        self._try_pending()

    def _on_depth(self, data: bytes) -> None:
        sample = self._read("depth", depth_from_cdr, data)
        if sample is None or not self._heard_at("depth", sample.time):
            return
        if not all(math.isfinite(v) for v in (sample.depth_m, sample.variance_m2)):
            self._refuse_content("depth", f"depth_m = {sample.depth_m!r} (variance {sample.variance_m2!r}) at stamp "
                                          f"{sample.time!r} is not finite")
            return
        if sample.depth_m < DEPTH_M.low - SURFACE_MARGIN_M or sample.depth_m > DEPTH_M.high:
            self._refuse_content("depth", f"depth_m = {sample.depth_m!r} m is outside "
                                          f"[{DEPTH_M.low - SURFACE_MARGIN_M:g}, {DEPTH_M.high:g}] m")
            return
        if self.depth is not None and sample.time < self.depth.time:
            return
        self.depth = sample
        self._try_pending()

    def _on_actuators(self, data: bytes) -> None:
        sample = self._read("actuator state", command_from_cdr, data)
        if sample is None or not self._heard_at("actuator state", sample.time):
            return
        if not all(math.isfinite(v) for v in sample.values):
            self._refuse_content("actuator state", f"a field is not finite: {sample.values} at stamp {sample.time!r}")
            return
        if self.actuators is not None and sample.time < self.actuators.time:
            return
        reason = actuator_implausibility(sample, self.actuators, self.autopilot.params)
        if reason:
            self._refuse_content("actuator state", f"{reason} (from '{sample.source}')")
            return
        self.actuators = sample
        self._try_pending()

    def _check_fin_publishers(self) -> None:
        """Stop trusting the measured fins while anyone but one publisher writes them (the graph, wall time)."""
        names = publisher_names(self, self._name(topics.ACTUATOR_STATE))
        trusted = len(names) <= 1
        if trusted != self.fins_trusted:
            if trusted:
                self.get_logger().warning(f"one publisher on {self._name(topics.ACTUATOR_STATE)} again ({names}): "
                                          "the measured fins are used again")
            else:
                self.get_logger().error(f"{len(names)} publishers on {self._name(topics.ACTUATOR_STATE)} ({names}): "
                                        "the measured fins are not trusted; flying on the commanded ones")
            self.fins_trusted = trusted

    def _on_water(self, data: bytes) -> None:
        sample = self._read("water velocity", water_velocity_from_cdr, data)
        if sample is None or not self._heard_at("water velocity", sample.time):
            return
        values = (sample.u, sample.v, sample.w)
        if not all(math.isfinite(v) for v in values):
            self._refuse_content("water velocity", f"a field is not finite: {values} at stamp {sample.time!r}")
            return
        low, high = SPEED_MPS.low - WATER_SPEED_MARGIN_MPS, SPEED_MPS.high + WATER_SPEED_MARGIN_MPS
        if not low <= sample.u <= high:
            self._refuse_content("water velocity", f"forward speed through the water u = {sample.u!r} m/s is "
                                                   f"outside [{low:g}, {high:g}] m/s")
            return
        if self.water is not None and sample.time < self.water.time:
            return
        self.water = sample
        self._try_pending()

    def _ready(self, t: float) -> bool:
        if self.setpoint is None:
            return False
        if not self.wait_for_setpoint:
            return True
        heard = self._heard
        # what is awaited is the control instant the sample belongs to: in lockstep the sample is at
        # the instant; a node that keeps only the newest sample may take the one just after it (paced),
        # while the guidance stamps its setpoint, and the speed log its reading, at the instant itself
        instant = math.floor(t / self.clock_.period + 1e-9) * self.clock_.period - 1e-9
        # the measured fins and the speed log are waited for once they are heard at all (a plant
        # without them is flown on the controller's own commands and on the odometry's speed)
        optional_ready = all(heard[what] == -math.inf or heard[what] >= instant
                             for what in ("actuator state", "water velocity"))
        return heard["setpoint"] >= instant and heard["depth"] >= instant and optional_ready

    def _try_pending(self) -> None:
        if self.pending is not None and self._ready(self.pending.time):
            meas, self.pending = self.pending, None
            self._step(meas)

    def _on_odometry(self, data: bytes) -> None:
        try:
            meas = odometry_from_cdr(data)[0]
        except (OdometryError, CdrError) as exc:
            self._reject("odometry", str(exc))
            return
        if self._stamp_refused("odometry", meas.time):
            return
        if self.last_odometry_time is not None and meas.time <= self.last_odometry_time:
            if meas.time < self.last_odometry_time:  # out of order: counted (a sample from ahead hides the rest)
                self._reject("odometry", f"stamp {meas.time:.3f} s is older than the last one taken "
                                         f"({self.last_odometry_time:.3f} s)")
            return
        self.last_odometry_time = meas.time
        if self.safe:
            self.get_logger().info(f"odometry is back at t = {meas.time:.2f} s; resuming")
            self.safe, self.fault = False, ""
        if not self.clock_.is_due(meas.time):
            return
        self.pending = meas
        self._try_pending()

    # ------------------------------------------------------------------ control
    def _step(self, meas: OdometrySample) -> None:
        depth = self.depth
        if depth is not None and abs(depth.time - meas.time) < 1.0:
            bound = max(DEPTH_AGREEMENT_M, 6.0 * math.sqrt(max(depth.variance_m2, 0.0)))
            if abs(depth.depth_m - meas.z) <= bound:
                meas = meas.with_depth(depth.depth_m)  # the depth sensor, not the navigation solution
            else:
                self._reject("depth", f"depth_m = {depth.depth_m!r} m disagrees with the odometry's {meas.z:.3f} m "
                                      f"by more than {bound:g} m; flying on the odometry")
        water = self.water
        if water is not None and abs(water.time - meas.time) < 1.0:
            meas = meas.with_water_speed(water.u)  # the schedule's speed: through the water
        self.input_age_s = max(0.0, self._now() - meas.time)
        if self.input_age_s > self.autopilot.sample_time_s + 1e-9:
            self.late_steps += 1
            self._refusal_log(f"late: acting at t = {self._now():.3f} s on the sample of t = {meas.time:.3f} s "
                              f"({self.input_age_s:.3f} s old; late steps {self.late_steps})")
        try:
            fins = self.actuators if (self.fins_trusted and self.actuators is not None
                                      and abs(self.actuators.time - meas.time) < 1.0) else None
            command = self.autopilot.step(meas, self._setpoint_for(meas.time), fins)
        except (MeasurementError, SetpointError) as exc:
            self._reject("measurement", str(exc))
            command = self._safe_command(f"controller refused its input: {exc}")
        values = (command.bow, command.stern, command.rudder, command.thrust)
        if not all(math.isfinite(v) for v in values):
            command = self._safe_command(f"controller produced a non-finite command {values}")
        self._publish(meas.time, command)
        if command.mode != "safe":
            self._after_step(meas)

    def _setpoint_for(self, t: float):
        """The setpoint to fly at ``t`` [s]: a path follower's rudder and thrust only while they are fresh.

        A heading is a reference the autopilot's own loop closes; a rudder is open loop. So a
        setpoint that commands the rudder and the thrust (guidance_law 'lyapunov') older than
        :data:`STALE_DIRECT_S` (the guidance silent, its messages lost) is flown as its heading and
        speed by the autopilot's own loops instead, and that is logged (once per spell).
        """
        sp = self.setpoint
        if not getattr(sp, "commands_rudder_and_thrust", False) or t - self.setpoint_time <= STALE_DIRECT_S:
            self._direct_stale = False
            return sp
        if not self._direct_stale:
            self._direct_stale = True
            self.get_logger().warning(f"the path follower's rudder and thrust of t = {self.setpoint_time:.2f} s are "
                                      f"{t - self.setpoint_time:.2f} s old at t = {t:.2f} s: flying its heading "
                                      "and speed with this controller's own loops until a fresh one comes")
        held = copy.copy(sp)
        held.commands_rudder_and_thrust = False
        return held

    def _after_step(self, meas: OdometrySample) -> None:
        """What a controller adds after a step's command is out (the MPC: its predicted path)."""

    def _safe_command(self, reason: str) -> Command:
        b, s, r, t = SAFE_COMMAND
        return Command(b, s, r, t, mode="safe", fault_reason=reason)

    def _check_odometry(self) -> None:
        now = self._now()
        if self.last_odometry_time is None or now <= 0.0:
            return
        silent = now - self.last_odometry_time
        if silent > self.odometry_timeout and not self.safe:
            self.safe = True
            self.fault = f"odometry lost for {silent:.2f} s (timeout {self.odometry_timeout} s)"
            self.get_logger().error(self.fault + ": safe command")
        if self.safe:
            self._publish(now, self._safe_command(self.fault))

    def status(self) -> dict:
        """The node's counts (what its status file holds)."""
        return {"node": self.get_name(), "steps": self.steps, "safe_commands": self.safe_commands,
                "rejected_inputs": self.rejected_inputs, "refused_ahead": self.refused_ahead,
                "clock_refreshed": self.clock_refreshed, "late_steps": self.late_steps,
                "interference": self.interference, "guard_refused": dict(self.guard.refused)}

    def write_status(self) -> None:
        """The status file (``status_file``), if one was asked for."""
        if self.status_path and not self._status_failed:
            write_status_file(self.status_path, self.status(), self.get_logger(), self)

    def _publish(self, t: float, command: Command) -> None:
        command = clamp_command(command, self.autopilot.params)  # the last guard, whatever the core returned
        if command.mode == "safe":
            self.safe_commands += 1
        else:
            self.steps += 1
        lim = getattr(self.autopilot, "params", None)
        fin_limit = lim.fin_limit if lim is not None else 1.0
        source = self.autopilot.name if command.mode != "safe" else "safe"
        # pre-serialized (infante_ros.control_messages): the conversions' messages, only the numbers packed
        self.pub_command.publish(command_message(self._command_cdr, t, command.bow, command.stern, command.rudder,
                                                 command.thrust, source))
        saturated = tuple(abs(v) >= 0.99 * fin_limit for v in (command.bow, command.stern, command.rudder))
        self.pub_status.publish(status_message(
            self._status_cdr, t, self.autopilot.name, command.mode, command.solver_status, command.fault_reason,
            saturated, solve_time_us=command.solve_time_us, iterations=command.iterations,
            scheduled_speed_mps=command.scheduled_speed, active_constraints=command.active_constraints,
            max_slack=command.max_slack if math.isfinite(command.max_slack) else -1.0,
            rejected_inputs=self.rejected_inputs, late_steps=self.late_steps, input_age_s=self.input_age_s))
