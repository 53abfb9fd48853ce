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

Navigation (``navigation:=estimated``): the node samples the vehicle's sensors
(:class:`infante_sim.sensors.SensorSuite`, ``config/sensors.yaml`` or ``sensors_file``) at every
step and publishes them instead of the navigation solution: ``/infante/imu``
(sensor_msgs/Imu, 100 Hz, with the AHRS attitude), ``/infante/dvl``
(geometry_msgs/TwistWithCovarianceStamped, bottom track, while in lock), ``/infante/pressure``
(sensor_msgs/FluidPressure [Pa]), ``/infante/gnss`` (sensor_msgs/NavSatFix, at the surface
only), and the truth on ``/infante/ground_truth/odometry`` (never on /tf). The estimator
(infante_nav's node) then owns ``/infante/odometry``, ``/infante/depth`` and ``odom -> base_link``.
At each instant the aiding sensors are published before the IMU, whose reading closes it.
"""

from __future__ import annotations

import functools
import math
import sys
import time as wall

from geometry_msgs.msg import TwistStamped, TwistWithCovarianceStamped
from infante_core.errors import InputError, printable
from infante_core.ranges import (
    CURRENT_HORIZONTAL_MPS,
    CURRENT_VERTICAL_MPS,
    DEPTH_M,
    HEADING_RAD,
    POSITION_M,
    SPEED_MPS,
)
from infante_core.samples import OdometrySample
from infante_core.stamps import MAX_LEAD_S, RefusalLog
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, Imu, NavSatFix
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker

from infante_msgs.msg import ActuatorCommand, CoordinationState, DepthStamped
from infante_msgs.srv import ResetSimulation
from infante_ros import topics
from infante_ros.cdr_inputs import CdrError, command_from_cdr
from infante_ros.cdr_templates import raw_sender, stamp_parts
from infante_ros.conversions import (
    dvl_to_ros,
    gnss_to_ros,
    imu_to_ros,
    pressure_to_ros,
    static_transforms,
    time_from_ros,
    time_to_ros,
    vehicle_marker_to_ros,
    with_vehicle_frames,
)
from infante_ros.discovery import SECOND_STACK, graph_interference
from infante_ros.instant_messages import encode_instant, encode_odometry, encode_water_velocity, instant_templates
from infante_ros.parameters import flag, float_list, guard_parameters, load_from_parameter, text
from infante_ros.parameters import float_range as _float
from infante_ros.parameters import int_range as _int
from infante_ros.publisher_guard import PublisherGuard
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_ros.status_file import write_status_file
from infante_ros.vehicle import vehicle_of
from infante_sim.envelope import Envelope
from infante_sim.fleet_lockstep import FleetLockstep, ModemMessage
from infante_sim.params import load_parameters
from infante_sim.sensors import SensorFaults, SensorSuite, load_sensor_parameters
from infante_sim.simulator import CurrentConfig, NoiseConfig, SimulationDiverged, Simulator
from infante_sim.vehicle_mesh import vehicle_triangles

CLOCK_QOS = qos_from_spec(topics.CLOCK)
SENSOR_QOS = qos_from_spec(topics.ODOMETRY)
COMMAND_QOS = qos_from_spec(topics.ACTUATOR_COMMAND)

MAX_BURST = 200
#: Wall time a simulator process waits at its end for its readers to acknowledge the last samples [s].
DELIVERY_WAIT_S = 10.0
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
#: Wall time between two notes that the run still holds at t = 0 for its first command [s].
FIRST_COMMAND_LOG_S = 10.0
#: Wall time between two writes of the status file [s].
STATUS_PERIOD_S = 1.0
TOPIC_ODOMETRY = topics.ODOMETRY.name
TOPIC_DEPTH = topics.DEPTH.name
TOPIC_COMMAND = topics.ACTUATOR_COMMAND.name
TOPIC_ACTUATOR_STATE = topics.ACTUATOR_STATE.name


class SimNode(Node):
    """Thin ROS wrapper of :class:`infante_sim.simulator.Simulator`."""

    def __init__(self, fleet: FleetLockstep | None = None, **kwargs):
        super().__init__("infante_sim", **kwargs)
        # a fleet's member (one process): stepping held to the fleet's time, /clock the fleet's (fleet_lockstep.py)
        self.fleet = fleet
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
        dp("wait_for_sensor_subscribers", 0, _int("navigation estimated: and the IMU this many", 0, 100))
        dp("start_settle_s", 0.3, _float("wall time to let discovery settle once the subscribers are there [s]; "
                                         "a sample sent before a reader has matched the writer is lost", 0.0, 60.0))
        dp("initial_depth_m", 0.0, _float("initial depth, positive down [m] (within the depth rating)", DEPTH_M))
        dp("initial_speed_mps", 2.0, _float("initial trimmed forward speed [m/s]", SPEED_MPS))
        dp("initial_heading_rad", 0.0, _float("initial compass heading (NED yaw) [rad]", HEADING_RAD))
        dp("initial_north_m", 0.0, _float("initial position north of the origin [m] (a fleet's vehicles: apart)",
                                          POSITION_M))
        dp("initial_east_m", 0.0, _float("initial position east of the origin [m]", POSITION_M))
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
        dp("navigation", "truth", text("'truth' (publish the navigation solution) or 'estimated' (publish the "
                                       "sensors and the ground truth; an estimator owns the odometry)"))
        dp("sensors_file", "", text("sensor parameter YAML (navigation estimated); empty = the package's"))
        dp("sensor_seed", 0, _int("random seed of the navigation sensors", 0, 2**31 - 1))
        dp("water_depth_m", 100.0, _float("the sea floor's depth (the DVL's altitude) [m]", 1.0, 12000.0))
        dp("dvl_dropouts", [0.0], float_list("flat [start, end, ...] [s] of DVL dropouts; [0.0] = none"))
        dp("pressure_outliers", [0.0], float_list("flat [start, readings, offset_m, ...] pressure outlier "
                                                  "bursts; [0.0] = none"))
        dp("gyro_bias_steps", [0.0], float_list("flat [time, x, y, z, ...] [s, rad/s] gyro bias jumps; "
                                                "[0.0] = none"))
        dp("wait_for_first_command", True, flag("hold the run at t = 0 until a command for it is taken (re-sending "
                                                "that instant to every reader that joins meanwhile): the nodes may "
                                                "start in any order and the silence check starts with the controller"))
        dp("status_file", "", text("a JSON file kept with the run's state and counts (every second of wall time "
                                   "and at the end; empty: none): how a process-per-node run reports"))
        dp("lost_at_s", 0.0, _float("a drill: the vehicle is declared lost at the first pause at or after this sim "
                                    "time [s] (a fleet's member lost mid-mission); 0 = never", 0.0, 1e7))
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
        north, east = gp("initial_north_m").value, gp("initial_east_m").value
        if north or east:  # the trimmed state, moved
            state = list(self.sim.state)
            state[0], state[1] = float(north), float(east)
            self.sim.reset(state)
        self.plant_hash = params.hash()
        self.command_period = gp("command_period_s").value
        self.hold = gp("lockstep_hold_s").value
        self.duration = gp("duration_s").value
        self.wait_for_subscribers = gp("wait_for_subscribers").value
        self.wait_for_sensor_subscribers = gp("wait_for_sensor_subscribers").value
        self.start_settle = gp("start_settle_s").value
        self._ready_since: float | None = None

        self.navigation = gp("navigation").value
        if self.navigation not in ("truth", "estimated"):
            raise InputError(f"parameter 'navigation' must be 'truth' or 'estimated', got {self.navigation!r}")
        self.sensors = self._sensor_suite() if self.navigation == "estimated" else None
        # the vehicle this node simulates: the default one (/infante/..., frames odom, base_link) in the root
        # namespace, else its namespace's (--ros-args -r __ns:=/infante_1: /infante_1/..., infante_1/base_link)
        self.vehicle = vehicle_of(self)
        name = functools.partial(topics.resolve, vehicle=self.vehicle)
        self.topic_odometry = name(TOPIC_ODOMETRY)
        # a fleet's member publishes no /clock: the fleet's one clock is its FleetLockstep's
        self.pub_clock = self.create_publisher(Clock, "/clock", CLOCK_QOS) if fleet is None else None
        if self.sensors is None:
            self.pub_odom = self.create_publisher(Odometry, self.topic_odometry, SENSOR_QOS)
            self.pub_depth = self.create_publisher(DepthStamped, name(TOPIC_DEPTH), SENSOR_QOS)
        else:  # the estimator publishes those: the simulator gives the truth and the sensors
            self.pub_odom = self.create_publisher(Odometry, name(topics.GROUND_TRUTH.name), SENSOR_QOS)
            self.pub_imu = self.create_publisher(Imu, name(topics.IMU.name), SENSOR_QOS)
            self.pub_dvl = self.create_publisher(TwistWithCovarianceStamped, name(topics.DVL.name), SENSOR_QOS)
            self.pub_dvl_water = None  # published only by a unit that gives a water track
            if self.sensor_params.dvl.water_track_on():
                self.pub_dvl_water = self.create_publisher(TwistWithCovarianceStamped, name(topics.DVL_WATER.name),
                                                           SENSOR_QOS)
            self.pub_pressure = self.create_publisher(FluidPressure, name(topics.PRESSURE.name), SENSOR_QOS)
            self.pub_gnss = self.create_publisher(NavSatFix, name(topics.GNSS.name), SENSOR_QOS)
        self.pub_water = self.create_publisher(TwistStamped, name(topics.WATER_VELOCITY.name), SENSOR_QOS)
        self.pub_tf = self.create_publisher(TFMessage, topics.TF.name, qos_from_spec(topics.TF))
        self.pub_tf_static = self.create_publisher(TFMessage, topics.TF_STATIC.name, qos_from_spec(topics.TF_STATIC))
        self.pub_tf_static.publish(self._framed(static_transforms(0.0, in_map=bool(self.vehicle))))
        self.pub_marker = self.create_publisher(Marker, name(topics.VEHICLE_MARKER.name),
                                                qos_from_spec(topics.VEHICLE_MARKER))
        self._hull = vehicle_triangles(self.sim.params)
        self._next_marker_s = 0.0
        self.pub_actuators = self.create_publisher(ActuatorCommand, name(TOPIC_ACTUATOR_STATE), SENSOR_QOS)
        self._messages = {"imu": self._framed(Imu())}
        self._templates = instant_templates(self.sim.noise.depth_m ** 2, self.vehicle)
        self._send = {name: raw_sender(publisher) for name, publisher in (
            ("clock", self.pub_clock), ("odometry", self.pub_odom), ("actuators", self.pub_actuators),
            ("water", self.pub_water)) if publisher is not None}
        if self.sensors is None:
            self._send.update(tf=raw_sender(self.pub_tf), depth=raw_sender(self.pub_depth))
        if fleet is not None and fleet.channel is not None:  # this vehicle's modem on the fleet's acoustic channel
            self.pub_coordination = self.create_publisher(CoordinationState, name(topics.COORDINATION_IN.name),
                                                          qos_from_spec(topics.COORDINATION_IN))
        # one publisher (the controller): a reader that has matched a second one is refused from the intruder's
        # first command on (infante_ros.publisher_guard), and the run stops naming it
        self.guard = PublisherGuard(self, self._on_guard, enforce=gp("refuse_interference").value)
        self.guard.subscription(ActuatorCommand, name(TOPIC_COMMAND), self._on_command, COMMAND_QOS,
                                raw=True)  # read by infante_ros.cdr_inputs: the typed path's sample
        if fleet is not None and fleet.channel is not None:  # one publisher: the vehicle's coordination node
            self.guard.subscription(CoordinationState, name(topics.COORDINATION_OUT.name), self._on_modem,
                                    qos_from_spec(topics.COORDINATION_OUT))
        if gp("allow_reset").value:
            self.create_service(ResetSimulation, "/infante/reset", self._on_reset)
        self.lost_at_s = gp("lost_at_s").value
        self.dropped_messages = 0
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
        self.dropped_during_run = 0  # of those, the ones dropped while the run went on (not its last answer)
        self.resets = 0  # through the reset service (allow_reset), each logged with its numbers
        self.wait_for_first_command = gp("wait_for_first_command").value
        self.first_command_pending = False  # while True the run holds at t = 0
        self._first_wait_logged = 0.0
        self.status_path = gp("status_file").value
        self._status_written = 0.0
        self._status_failed = False
        self._started_wall = 0.0
        self._sensor_cache: tuple | None = None  # (step, readings): an instant sent again is the same instant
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

    def _sensor_suite(self) -> SensorSuite:
        """The navigation sensors from the parameters (their file, seed, sea floor and faults)."""
        gp = self.get_parameter

        def rows(name: str, size: int) -> tuple:
            flat = [float(v) for v in gp(name).value]
            if flat == [0.0]:
                return ()
            if len(flat) % size or not all(math.isfinite(v) for v in flat):
                raise InputError(f"parameter '{name}' must be finite numbers in groups of {size}, got {flat!r}")
            return tuple(tuple(flat[i:i + size]) for i in range(0, len(flat), size))

        pressure = tuple((a, int(n), off) for a, n, off in rows("pressure_outliers", 3))
        faults = SensorFaults(rows("dvl_dropouts", 2), pressure, rows("gyro_bias_steps", 4))
        params = load_from_parameter(self, "sensors_file", load_sensor_parameters)
        self.sensor_params = params
        return SensorSuite(params, self.sim.dt, gp("sensor_seed").value, faults, gp("water_depth_m").value,
                           self.sim.params.gravity)

    def _publish_sensors(self) -> None:
        """The sensors' readings of this step: the aiding ones first, the IMU (which closes the instant) last."""
        sim, p = self.sim, self.sensor_params
        cache = self._sensor_cache
        if cache is not None and cache[0] == sim.steps:
            readings = cache[1]
        else:
            readings = self.sensors.sample(sim.steps, sim.time, sim.state, sim.current_body())
            self._sensor_cache = (sim.steps, readings)
        t = readings.time
        if readings.dvl is not None:
            self.pub_dvl.publish(self._framed(dvl_to_ros(t, readings.dvl, self.sensors.dvl.sigma(readings.dvl) ** 2)))
        if readings.dvl_water is not None and self.pub_dvl_water is not None:
            self.pub_dvl_water.publish(self._framed(dvl_to_ros(t, readings.dvl_water,
                                                               self.sensors.dvl.water_sigma(readings.dvl_water) ** 2)))
        if readings.pressure_pa is not None:
            self.pub_pressure.publish(self._framed(pressure_to_ros(t, readings.pressure_pa, p.pressure.noise_pa ** 2)))
        if readings.gnss is not None:
            self.pub_gnss.publish(self._framed(gnss_to_ros(t, *readings.gnss, p.gnss.horizontal_noise)))
        imu = readings.imu
        rate = p.imu.rate_hz
        self.pub_imu.publish(self._framed(imu_to_ros(
            t, imu.angular_rate, imu.specific_force, imu.euler, p.imu.gyro_noise_density ** 2 * rate,
            p.imu.accel_noise_density ** 2 * rate, (p.ahrs.roll_pitch_noise ** 2, p.ahrs.roll_pitch_noise ** 2,
                                                    p.ahrs.heading_noise ** 2 + p.ahrs.heading_bias ** 2),
            self._messages["imu"])))

    # ------------------------------------------------------------------ publishing
    def _framed(self, msg):
        """``msg`` with this vehicle's frames (unchanged for the default vehicle)."""
        return with_vehicle_frames(msg, self.vehicle)

    def _publish_state(self) -> None:
        """One instant's messages, pre-serialized (:mod:`infante_ros.instant_messages`): the conversions' fields."""
        self._publish_reading(self.sim.measure_flat(), self.sim.state[12:16])

    def _publish_reading(self, reading, actual) -> None:
        """The messages of the instant of ``reading`` (``measure_flat``'s 17 values) with the fins ``actual`` [rad, N].

        With sensors, the simulator is at that instant (their models read its state).
        """
        t = reading[0]
        send = self._send
        if self.sensors is None:
            clock, odometry, tf, depth, actuators = encode_instant(self._templates, reading, actual)
            if self.fleet is None:  # a fleet's clock is the fleet's (FleetLockstep.moved)
                send["clock"](clock)
            send["odometry"](odometry)
            send["tf"](tf)
            send["depth"](depth)
        else:  # the truth, on its own topic (never on /tf); the estimator publishes /tf and depth
            encode = self._templates
            sec, nanosec = stamp_parts(t)
            actuators = encode["actuators"](sec, nanosec, *actual)
            if self.fleet is None:
                send["clock"](encode["clock"](sec, nanosec))
            tr = self._truth(t)
            send["odometry"](encode_odometry(self._templates, (t, tr.x, tr.y, tr.z, tr.phi, tr.theta, tr.psi,
                                                                tr.u, tr.v, tr.w, tr.p, tr.q, tr.r)))
        if self._speed_log_due(t):
            send["water"](encode_water_velocity(self._templates, t, *reading[14:17]))
        send["actuators"](actuators)
        if self.sensors is not None:
            self._publish_sensors()
        due = self._next_marker_s - 1e-9
        if not due - VEHICLE_MARKER_PERIOD_S < t < due:  # due, or time went back (a reset)
            self.pub_marker.publish(self._framed(vehicle_marker_to_ros(time_to_ros(t), self._hull)))
            self._next_marker_s = t + VEHICLE_MARKER_PERIOD_S

    def _truth(self, t: float) -> OdometrySample:
        """The true state as a navigation sample (velocity over ground: through the water plus the current)."""
        s = self.sim.state
        cb = self.sim.current_body()
        return OdometrySample(t, s[0], s[1], s[2], s[3], s[4], s[5], s[6] + cb[0], s[7] + cb[1], s[8] + cb[2],
                              s[9], s[10], s[11])

    def _speed_log_due(self, t: float) -> bool:
        """Whether the speed log reports at sim time ``t`` [s]: at the command period (10 Hz by default; else 0.1 s).

        That is when the controllers read it; a DVL water track gives 1-10 Hz.
        """
        period = self.command_period if self.command_period > 0 else 0.1
        k = t / period
        return abs(k - round(k)) < 1e-6

    def _command_due(self, t: float) -> bool:
        """Whether sim time ``t`` [s] is a command instant (a multiple of the command period)."""
        if self.command_period <= 0:
            return False
        k = t / self.command_period
        return abs(k - round(k)) < 1e-6

    def _ends_at(self, t: float) -> bool:
        """Whether sim time ``t`` [s] is the run's end (its duration; never without one)."""
        return self.duration > 0 and t >= self.duration - 1e-9

    def _pauses_at(self, t: float) -> bool:
        """Whether a lockstep run stops stepping after the step that ends at ``t`` (:meth:`_after_publish`)."""
        return self._ends_at(t) or self._command_due(t)

    def _after_publish(self) -> None:
        if self.lost_at_s > 0.0 and self.sim.time >= self.lost_at_s - 1e-9 and not self.lost:
            self._stop_lost(f"lost on purpose at sim time {self.sim.time:.2f} s (the drill's lost_at_s)")
            return
        if self._ends_at(self.sim.time):
            self.finished = True
            return
        if self.mode != "lockstep":
            return
        if self._command_due(self.sim.time):
            self.waiting_for = self.sim.time
            self._wait_started = wall.monotonic()

    # ------------------------------------------------------------------ stepping
    def _blocked(self) -> bool:
        return (self.finished or bool(self.diverged) or self.waiting_for is not None or self.first_command_pending
                or (self.fleet is not None and self.fleet.behind(self)))

    def _on_modem(self, msg: CoordinationState) -> None:
        """The coordination node's message for the channel: sent at its stamp, if it is this vehicle's own."""
        stamp = time_from_ros(msg.header.stamp)
        if not (math.isfinite(msg.gamma_m) and 0.0 <= stamp <= self.sim.time + MAX_LEAD_S) or \
                msg.vehicle != self.fleet.members.index(self):
            self.dropped_messages += 1
            self._refusal_log(f"dropped coordination message: vehicle {msg.vehicle}, gamma {msg.gamma_m!r}, "
                              f"stamp {stamp:.3f} s (dropped {self.dropped_messages})")
            return
        self.fleet.send(self, ModemMessage(int(msg.vehicle), float(msg.gamma_m), stamp))

    def deliver_coordination(self, message, arrival_s: float) -> None:
        """What the channel delivers to this vehicle at ``arrival_s`` [s], to its coordination node."""
        out = CoordinationState(vehicle=int(message.sender), gamma_m=float(message.gamma_m), arrival_s=arrival_s)
        out.header.stamp, out.header.frame_id = time_to_ros(message.stamp_s), "map"
        self.pub_coordination.publish(out)

    def wake(self) -> None:
        """A fleet member moved: step if no longer held (the timer runs :meth:`_advance` once)."""
        if self.mode == "lockstep" and self.started and not self._blocked():
            self._continue.reset()

    def _step_once(self) -> None:
        try:
            self.sim.step()
        except SimulationDiverged as exc:
            self._stop_diverged(exc)
            return
        self._publish_state()
        breach = self.envelope.breach(self.sim.time, self.sim.depth, self.sim.pitch, self.sim.last_command_time)
        if breach and not self.lost:
            self._stop_lost(breach)
            return
        self._after_publish()

    def _stop_diverged(self, exc: SimulationDiverged) -> None:
        self.diverged = str(exc)
        self.finished = True
        self.get_logger().error(str(exc))

    def _stop_lost(self, breach: str) -> None:
        self.lost = breach
        self.finished = True
        self.get_logger().error(f"vehicle lost: {breach}; the run has failed")

    def _advance(self) -> None:
        """Lockstep: step until the next command instant (or MAX_BURST steps).

        Without sensor models, the steps to the pause are taken in one compiled call
        (:meth:`_step_burst`) where the simulator can; else one by one. The same messages either way.
        """
        steps = 0
        while not self._blocked() and steps < MAX_BURST:
            burst = self._burst_length(MAX_BURST - steps)
            if burst > 1 and self.sensors is None and self.sim.compiled_advance(burst):
                self._step_burst(burst)
                steps += burst
            else:
                self._step_once()
                steps += 1
        if not self._blocked():
            self._continue.reset()
        if self.fleet is not None and steps:
            self.fleet.moved()

    def _burst_length(self, limit: int) -> int:
        """How many steps until the one after which the run pauses (a command instant, the end); at most ``limit``."""
        first, dt = self.sim.steps, self.sim.dt
        for k in range(1, limit + 1):
            if self._pauses_at((first + k) * dt):  # sim time after step k, as the simulator counts it
                return k
        return limit

    def _step_burst(self, n: int) -> None:
        """``n`` steps in one compiled call, then each step's messages and envelope check, as :meth:`_step_once` does.

        No step in between is a pause (:meth:`_burst_length`), so only the last one's
        :meth:`_after_publish` can act. A vehicle out of its envelope at step k takes the simulator
        back to that step (the run ends there, as step by step); a divergence at step k publishes the
        steps before it.
        """
        sim = self.sim
        diverged = None
        try:
            states, readings = sim.advance(n)
        except SimulationDiverged as exc:
            diverged, states, readings = exc, exc.states, exc.readings
        last_command = sim.last_command_time
        for k in range(len(readings)):
            reading, state = readings[k].tolist(), states[k]
            self._publish_reading(reading, state[12:16].tolist())
            breach = self.envelope.breach(reading[0], float(state[2]), float(state[4]), last_command)
            if breach and not self.lost:
                sim.rewind_advance(k)
                self._stop_lost(breach)
                return
        if diverged is not None:
            self._stop_diverged(diverged)
            return
        self._after_publish()

    def _on_continue(self) -> None:
        self._continue.cancel()
        self._advance()

    def _on_paced_timer(self) -> None:
        if self.started and not self.finished and not self.diverged and not self.first_command_pending:
            if self.fleet is not None and self.fleet.behind(self):
                return  # a fleet's member keeps to the fleet's time: it waits for the one behind
            self._step_once()
            if self.fleet is not None:
                self.fleet.moved()

    def _start(self) -> None:
        self.started = True
        self.first_command_pending = self.wait_for_first_command
        self._started_wall = wall.monotonic()
        self._publish_state()
        self._after_publish()
        self.write_status()
        if self.fleet is not None:
            self.fleet.moved()  # the fleet's clock at t = 0
        if self.mode == "lockstep":
            self._advance()

    def _reader_counts(self) -> tuple[int, int]:
        """How many readers the first instant's messages have (odometry or the truth, and the IMU) [count]."""
        return (self.pub_odom.get_subscription_count(),
                self.pub_imu.get_subscription_count() if self.sensors is not None else 0)

    def _hold_first_instant(self) -> None:
        """While the run holds at t = 0 for its first command: a note every FIRST_COMMAND_LOG_S of wall time.

        A node that joins late still gets the first instant: the stack's data topics are transient
        local (:mod:`infante_ros.topics`), so a reader that matches after it went out is handed it.
        """
        waited = wall.monotonic() - self._started_wall
        if waited - self._first_wait_logged >= FIRST_COMMAND_LOG_S:
            self._first_wait_logged = waited
            self.get_logger().info(f"holding at t = 0 for the first command ({waited:.0f} s of wall time so far; "
                                   f"readers of the odometry: {self._reader_counts()[0]})")

    def _on_guard(self, reason: str) -> None:
        """A second publisher on the command topic (:class:`~infante_ros.publisher_guard.PublisherGuard`)."""
        if not self.interference:
            self.interference = reason
            self.finished = True
            self.get_logger().error(f"{reason}; the simulation stopped")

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

    def _subscribers_there(self) -> bool:
        """Whether the run's readers are there: odometry's (the graph's count when an estimator publishes it)."""
        if self.sensors is None:
            return self.pub_odom.get_subscription_count() >= self.wait_for_subscribers
        return (self.count_subscribers(self.topic_odometry) >= self.wait_for_subscribers
                and self.pub_imu.get_subscription_count() >= self.wait_for_sensor_subscribers)

    def _on_watchdog(self) -> None:
        if not self.started:
            if not self._subscribers_there():
                self._ready_since = None
            elif self._ready_since is None:
                self._ready_since = wall.monotonic()
            if self._ready_since is not None and wall.monotonic() - self._ready_since >= self.start_settle:
                self._start()
            return
        if wall.monotonic() - self._status_written >= STATUS_PERIOD_S:
            self.write_status()
        if self.first_command_pending:
            self._hold_first_instant()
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
                if self.first_command_pending and abs(stamp - now) <= 1e-6:
                    return None  # (no command period: the first command is for now)
                return f"stamped {stamp:.3f} s while no command is awaited (sim time {now:.3f} s)"
            if abs(stamp - self.waiting_for) > 1e-6:
                return f"stamped {stamp:.3f} s, not for the awaited instant {self.waiting_for:.3f} s"
            return None
        if stamp > now + MAX_LEAD_S or stamp < now - PACED_STAMP_WINDOW_S:
            return (f"stamped {stamp:.3f} s, outside [{now - PACED_STAMP_WINDOW_S:.3f}, {now + MAX_LEAD_S:.3f}] s "
                    f"around the sim time")
        return None

    def _on_command(self, data: bytes) -> None:
        try:
            command = command_from_cdr(data)
        except CdrError as exc:
            self.dropped_commands += 1
            self._refusal_log(f"dropped command: {exc} (dropped {self.dropped_commands})")
            return
        stamp = command.time
        refusal = self._command_refusal(stamp)
        if refusal is not None:
            self.dropped_commands += 1
            if not self.finished:  # after the end, the last answer is expected
                self.dropped_during_run += 1
                self._refusal_log(f"dropped command from {printable(command.source)}: {refusal} "
                                  f"(dropped {self.dropped_commands})")
            return
        check = self.sim.apply_command(command.values)
        if not check.accepted:
            self._refusal_log(f"rejected command from {printable(command.source)}: {check.reason} "
                              f"(rejected {self.sim.rejected_commands}; holding the last valid one)")
            return
        self.applied_commands += 1
        if self.first_command_pending:
            self.first_command_pending = False
            self.get_logger().info(f"first command from {printable(command.source)} after "
                                   f"{wall.monotonic() - self._started_wall:.2f} s of wall time: the run goes on")
        if any(check.saturated):
            self._refusal_log(f"command from {printable(command.source)} saturated at the limits {check.saturated}")
        if self.waiting_for is not None and stamp >= self.waiting_for - 1e-6:
            self.waiting_for = None
            self._advance()
        elif self.mode == "lockstep" and self.command_period <= 0:
            self._advance()

    def status(self) -> dict:
        """The run's state and counts (what the status file holds; JSON-ready)."""
        sim = self.sim
        return {"node": self.get_name(), "started": self.started, "finished": self.finished,
                "holding_for_first_command": self.first_command_pending, "sim_time_s": sim.time, "steps": sim.steps,
                "duration_s": self.duration, "lost": self.lost, "interference": self.interference,
                "diverged": self.diverged, "applied_commands": self.applied_commands,
                "missed_commands": self.missed_commands, "dropped_commands": self.dropped_commands,
                "dropped_commands_during_run": self.dropped_during_run, "rejected_commands": sim.rejected_commands,
                "safe_command_episodes": sim.safe_episodes, "safe_command_s": round(sim.safe_steps * sim.dt, 6),
                "resets": self.resets}

    def write_status(self) -> None:
        """The status file, replaced whole (a reader never sees half of one); a failure is said once."""
        self._status_written = wall.monotonic()
        if not self.status_path or self._status_failed:
            return
        write_status_file(self.status_path, self.status(), self.get_logger(), self)

    def wait_for_delivery(self, timeout_s: float = DELIVERY_WAIT_S) -> bool:
        """Wait (at most ``timeout_s`` of wall time) until every reader has acknowledged what was published.

        A process that exits as soon as its run is over takes its unacknowledged samples with it: a
        recorder in another process that lags behind would lose the run's last steps. False when a
        reader did not acknowledge in time.
        """
        deadline = wall.monotonic() + timeout_s
        late = []
        for publisher in list(self.publishers):
            left = max(0.0, deadline - wall.monotonic())
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                late.append(publisher.topic_name)
        if late:  # said, not hidden: a reader that lags this much may miss the run's last samples
            self.get_logger().warning(f"readers of {', '.join(late)} did not acknowledge the last samples within "
                                      f"{timeout_s:g} s of wall time; a recorder may lack the run's end")
        return not late

    def _on_reset(self, request: ResetSimulation.Request, response: ResetSimulation.Response):
        before = (self.sim.state[0], self.sim.state[1], self.sim.depth)
        try:
            self.sim.reset(None, request.surge_speed_mps, request.depth_m, request.heading_rad, keep_time=True)
        except ValueError as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warning(f"reset refused at t = {self.sim.time:.3f} s: {exc}")
            return response
        after = (self.sim.state[0], self.sim.state[1], self.sim.depth)
        jump = math.dist(before, after)
        self.resets += 1
        self._sensor_cache = None
        self.get_logger().warning(
            f"reset by a service call at t = {self.sim.time:.3f} s: the vehicle moved {jump:.1f} m, from "
            f"(north {before[0]:.1f}, east {before[1]:.1f}, depth {before[2]:.1f}) m to (north {after[0]:.1f}, "
            f"east {after[1]:.1f}, depth {after[2]:.1f}) m, speed {request.surge_speed_mps:g} m/s, heading "
            f"{request.heading_rad:g} rad (resets {self.resets})")
        self.finished = False
        self.diverged = ""
        self.waiting_for = None
        if self.started:
            self._publish_state()
            self._after_publish()
            if self.mode == "lockstep":
                self._advance()
        response.success, response.message = True, f"reset to depth {request.depth_m} m (moved {jump:.1f} m)"
        return response


def _at_exit(node: SimNode) -> None:
    if node.finished:  # a run's end, not a Ctrl-C: the readers' acknowledgements first
        node.wait_for_delivery()


def main(args=None) -> int:
    """Run the simulator until its duration is reached, Ctrl-C or SIGTERM (exit 1 if it diverged)."""
    return spin_node(SimNode, args, until=lambda node: node.finished, on_exit=_at_exit,
                     exit_code=lambda node: 1 if node.diverged else 3 if node.interference or node.lost else 0)


if __name__ == "__main__":
    sys.exit(main())
