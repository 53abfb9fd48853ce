"""The guidance node: paths and depth/speed profiles -> GuidanceSetpoint.

Paths: LOS on a circle, a helix, waypoint lines, a lawnmower (see infante_control.guidance.core).

Subscribes to odometry; at every multiple of ``period_s`` of sim time it publishes the
setpoint stamped with that instant (so a controller in lockstep can wait for it) and the LOS
aim point (``/infante/los_target``, a visualization_msgs/Marker sphere in ``odom`` ENU, for viewers),
and the path (nav_msgs/Path, transient local, in ``odom`` ENU) at start and on a change.
Out-of-range settings are refused at parameter time, with the value and the bound named.

Parameters are read-only once the node runs, except those named in ``live_parameters`` (a
comma-separated list, empty by default): a change of one of those goes through the guidance
core's validation and is logged with its old and new value; any other change (and any change
of ``use_sim_time``) is refused and logged. A mission's stack has none live.
"""

from __future__ import annotations

import copy
import functools
import math
import sys

from infante_core.errors import InputError
from infante_core.ranges import DEPTH_M, FORMATION_SPEED_MPS, HEADING_RAD
from infante_core.stamps import RefusalLog, StampGate
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker

from infante_control.common.sampling import SampleClock
from infante_control.guidance.core import GuidanceConfigError, build_guidance, guidance_defaults, same_geometry
from infante_msgs.msg import FormationSpeed, GuidanceSetpoint
from infante_ros import topics
from infante_ros.cdr_inputs import CdrError, odometry_from_cdr
from infante_ros.control_messages import setpoint_encoder, setpoint_message, target_encoder, target_message
from infante_ros.conversions import OdometryError, path_to_ros, time_from_ros, with_vehicle_frames
from infante_ros.parameters import flag, float_list, float_range, guard_parameters, int_range, text
from infante_ros.publisher_guard import PublisherGuard, refresh_sim_clock
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_ros.vehicle import topic_name, vehicle_of
from infante_sim.params import load_parameters

#: Descriptors (unit and meaning) of the guidance parameters; defaults from guidance_defaults. All but the
#: period are applied live, through the guidance core's validation (a bad value is refused, naming it).
DESCRIPTORS = {
    "period_s": float_range("setpoint period [s] (read once)", 0.001, 10.0),
    "path": text("'circle', 'helix' (the circle, helix_depth_per_lap_m from depth_m to depth_final_m), "
                 "'waypoints', 'lawnmower' or 'none' (hold heading_rad)", read_only=False),
    "heading_rad": float_range("heading held without a path (compass, NED) [rad]", HEADING_RAD, read_only=False),
    "circle_center_north_m": float_range("circle centre, north [m]", read_only=False),
    "circle_center_east_m": float_range("circle centre, east [m]", read_only=False),
    "circle_radius_m": float_range("circle radius [m]", read_only=False),
    "circle_clockwise": flag("travel clockwise seen from above", read_only=False),
    "helix_depth_per_lap_m": float_range("helix: depth change per lap [m]", read_only=False),
    "waypoints": float_list("'waypoints': flat [n0, e0, n1, e1, ...] (NED) [m]", read_only=False),
    "acceptance_radius_m": float_range("waypoint circle of acceptance (sharp corners) [m]", read_only=False),
    "fillet_radius_m": float_range("round each corner with an arc of this radius (0: sharp corners) [m]",
                                   read_only=False),
    "lawnmower_start_north_m": float_range("lawnmower: first leg's start, north [m]", read_only=False),
    "lawnmower_start_east_m": float_range("lawnmower: first leg's start, east [m]", read_only=False),
    "lawnmower_heading_rad": float_range("lawnmower: first leg's course (compass) [rad]", read_only=False),
    "lawnmower_leg_length_m": float_range("lawnmower: leg length [m]", read_only=False),
    "lawnmower_spacing_m": float_range("lawnmower: distance between legs [m]", read_only=False),
    "lawnmower_legs": int_range("lawnmower: number of legs", 1, 1000, read_only=False),
    "lawnmower_turn_right": flag("lawnmower: each next leg to the right of the one before", read_only=False),
    "lookahead_m": float_range("line-of-sight lookahead distance [m]", read_only=False),
    "turn_radius_m": float_range("tightest turn asked for: the heading setpoint turns at most U / turn_radius_m, "
                                 "with that yaw-rate feed-forward (0: unlimited) [m]", read_only=False),
    "guidance_law": text("'los', 'ilos' (integral), 'alos' (adaptive sideslip, the default) or 'lyapunov' (the "
                         "seed's backstepping path follower: it commands the rudder and the thrust); another law "
                         "starts from zero", read_only=False),
    "alos_gain": float_range("ALOS adaptation gain gamma [1/m]", read_only=False),
    "ilos_sigma": float_range("ILOS integral weight sigma [-]", read_only=False),
    "los_max_correction_rad": float_range("bound on the ALOS/ILOS correction [rad]", read_only=False),
    "los_adapt_band_m": float_range("ALOS/ILOS adapt only within this cross-track error [m]", read_only=False),
    "crab_compensation": flag("steer the course: subtract the measured crab angle atan2(v, u) over ground from the "
                              "heading setpoint", read_only=False),
    "crab_filter_bandwidth_rad_s": float_range("bandwidth of the tracking filter on the measured crab angle "
                                               "(0: unfiltered) [rad/s]", read_only=False),
    "follower_approach_angle_rad": float_range("'lyapunov': approach angle theta_a, in (0, pi/2] [rad]",
                                               read_only=False),
    "follower_approach_gain_per_m": float_range("'lyapunov': approach gain k_delta [1/m]", read_only=False),
    "follower_target_gain_per_s": float_range("'lyapunov': virtual target's gain k_s on the along-track error [1/s]",
                                              read_only=False),
    "follower_heading_gain_per_s": float_range("'lyapunov': heading error gain k_psi [1/s]", read_only=False),
    "follower_yaw_rate_gain_per_s": float_range("'lyapunov': yaw-rate error gain k_z [1/s]", read_only=False),
    "follower_coupling_gain": float_range("'lyapunov': weight k_g of the heading errors in V [rad^2/m^2]",
                                          read_only=False),
    "follower_surge_gain_per_s": float_range("'lyapunov': surge error gain k_u [1/s]", read_only=False),
    "follower_adaptation_rate": float_range("'lyapunov': scale of every adaptation gain (0: none) [-]",
                                            read_only=False),
    "follower_adaptation_bound": float_range("'lyapunov': box of each adapted coefficient, a fraction of its "
                                             "nominal value [-]", read_only=False),
    "follower_crab_filter_rad_s": float_range("'lyapunov': bandwidth of the crab's tracking filter [rad/s]",
                                              read_only=False),
    "follower_curvature_window_m": float_range("'lyapunov': the path's curvature averaged over this window "
                                               "around the target in the yaw-rate reference (0: exact) [m]",
                                               read_only=False),
    "depth_profile": text("'constant', 'step', 'pulse', 'ramp' or 'steps'", read_only=False),
    "depth_m": float_range("base depth, positive down [m]", read_only=False),
    "depth_final_m": float_range("final depth of 'step' and 'ramp' [m]", read_only=False),
    "depth_start_s": float_range("time the profile starts [s]", read_only=False),
    "pulse_amplitude_m": float_range("pulse amplitude (down positive) [m]", read_only=False),
    "pulse_period_s": float_range("pulse period [s]", read_only=False),
    "depth_rate_mps": float_range("ramp rate [m/s]", read_only=False),
    "depth_steps": float_list("'steps': flat [t0, d0, t1, d1, ...] [s, m]", read_only=False),
    "depth_rating_m": float_range("deepest depth accepted [m]", 1.0, DEPTH_M.high, read_only=False),
    "speed_mps": float_range("commanded forward speed [m/s]", read_only=False),
    "speed_final_mps": float_range("forward speed at the end of the ramp [m/s]", read_only=False),
    "speed_ramp_start_s": float_range("speed ramp start [s]", read_only=False),
    "speed_ramp_end_s": float_range("speed ramp end [s]; equal to the start = no ramp", read_only=False),
}


#: The parameters the core can take while it runs (``live_parameters`` names which of them may).
LIVE_CAPABLE = tuple(name for name, d in DESCRIPTORS.items() if not d.read_only)

#: Sim time between two LOS aim points on /infante/los_target [s] (viewers; the setpoint carries it
#: at every sample).
TARGET_PERIOD_S = 0.5


class GuidanceNode(Node):
    """Publishes the guidance setpoint at every control instant and the path (transient local)."""

    def __init__(self, **kwargs):
        super().__init__("infante_guidance", **kwargs)
        # its vehicle: the default one (/infante/...) in the root namespace, else its namespace's (/infante_1/...)
        self.vehicle = vehicle_of(self)
        self._name = functools.partial(topic_name, vehicle=self.vehicle)  # a topic spec's name for this vehicle
        self.declare_parameter("live_parameters", "", text(
            "comma-separated guidance parameters that may change while the node runs (empty: none)"))
        live = [n.strip() for n in self.get_parameter("live_parameters").value.split(",") if n.strip()]
        unknown = sorted(set(live) - set(LIVE_CAPABLE))
        if unknown:
            raise InputError(f"parameter 'live_parameters': {unknown} cannot be live; choose among "
                             f"{sorted(LIVE_CAPABLE)}")
        # the vehicle's depth rating, from the plant parameters: the default and the bound of depth_rating_m
        self.vehicle_rating_m = load_parameters().depth_rating
        defaults = guidance_defaults(self.vehicle_rating_m)
        for name, descriptor in DESCRIPTORS.items():
            descriptor = copy.copy(descriptor)
            descriptor.read_only = name not in live
            self.declare_parameter(name, defaults[name], descriptor)
        self.core = build_guidance(self._values(), self.vehicle_rating_m)
        self.clock_ = SampleClock(self.get_parameter("period_s").value)
        self.rejected_inputs = 0
        self.stamp_gate = StampGate("odometry")
        self._refusal_log = RefusalLog(self.get_logger().warning)
        self._setpoint_cdr, self._target_cdr = setpoint_encoder(self.vehicle), target_encoder(self.vehicle)
        self.pub_setpoint = self.create_publisher(GuidanceSetpoint, self._name(topics.SETPOINT),
                                                  qos_from_spec(topics.SETPOINT))
        self.pub_path = self.create_publisher(Path, self._name(topics.PATH), qos_from_spec(topics.PATH))
        self._next_target_s = 0.0
        self.pub_target = self.create_publisher(Marker, self._name(topics.LOS_TARGET), qos_from_spec(topics.LOS_TARGET))
        self.guard = PublisherGuard(self, lambda reason: self.get_logger().error(f"{reason}; the guidance stops"))
        self.guard.guard_clock()
        self.guard.subscription(Odometry, self._name(topics.ODOMETRY), self._on_odometry,  # the newest sample only;
                                qos_from_spec(topics.ODOMETRY, depth=1), raw=True)  # read by cdr_inputs
        # a fleet's member: the speed of its virtual target is the consensus's (its coordination node's)
        self.declare_parameter("formation_speed_input", False, flag(
            "take the virtual target's speed from formation_speed (a fleet's coordination node)"))
        self.formation_speed_mps: float | None = None
        if self.get_parameter("formation_speed_input").value:
            self.formation_gate = StampGate("formation speed")
            self.guard.subscription(FormationSpeed, self._name(topics.FORMATION_SPEED), self._on_formation_speed,
                                    qos_from_spec(topics.FORMATION_SPEED))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        guard_parameters(self, live)  # runs first: what is not live never reaches the core
        self._publish_path(0.0)

    @property
    def interference(self) -> str:
        """A second publisher on the odometry ("" while none): the guidance's run stops."""
        return self.guard.interference

    def _values(self, changes: list[Parameter] | None = None) -> dict:
        values = {name: self.get_parameter(name).value for name in DESCRIPTORS}
        for p in changes or []:
            values[p.name] = p.value
        return values

    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        try:
            core = build_guidance(self._values(changes), self.vehicle_rating_m)
        except (GuidanceConfigError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        same_path = same_geometry(core.path, self.core.path)
        core.carry_over(self.core)
        core.speed_override_mps = self.formation_speed_mps
        self.core = core
        if not same_path:
            self._publish_path(self.get_clock().now().nanoseconds * 1e-9)
        return SetParametersResult(successful=True)

    def _on_formation_speed(self, msg: FormationSpeed) -> None:
        """The consensus's speed for the virtual target [m/s]: finite, inside the commanded range, or refused."""
        t = time_from_ros(msg.header.stamp)
        speed = msg.speed_mps
        if self.formation_gate.refuse(t, self.get_clock().now().nanoseconds * 1e-9, self._refusal_log):
            self.rejected_inputs += 1
            return
        low, high = FORMATION_SPEED_MPS
        if not (math.isfinite(speed) and low <= speed <= high):
            self.rejected_inputs += 1
            self._refusal_log(f"rejected formation speed {speed!r} m/s: outside [{low:g}, {high:g}] m/s")
            return
        self.formation_speed_mps = float(speed)
        self.core.speed_override_mps = self.formation_speed_mps

    def _publish_path(self, t: float) -> None:
        self.pub_path.publish(with_vehicle_frames(path_to_ros(t, self.core.path_points(t)), self.vehicle))

    def _on_odometry(self, data: bytes) -> None:
        try:
            state, sec, nanosec = odometry_from_cdr(data)
        except (OdometryError, CdrError) as exc:
            self.rejected_inputs += 1
            self._refusal_log(f"rejected odometry: {exc}")
            return
        t = state.time
        if self.stamp_gate.refusal(t, self.get_clock().now().nanoseconds * 1e-9) is not None:
            refresh_sim_clock(self)  # judged against the /clock that has arrived, not an older one
        if self.stamp_gate.refuse(t, self.get_clock().now().nanoseconds * 1e-9, self._refusal_log):
            self.rejected_inputs += 1
            return
        if not self.clock_.is_due(t):
            return
        sp = self.core.update(t, state.x, state.y, math.atan2(state.v, state.u), state.u,  # crab over ground
                              measurement=state)
        # stamped with the odometry's stamp, to the nanosecond; frame odom (the path's and the odometry's)
        self.pub_setpoint.publish(setpoint_message(
            self._setpoint_cdr, sec, nanosec, depth_profile=sp.depth_profile, depth_m=sp.depth_m,
            pitch_rad=sp.pitch_rad, heading_rad=sp.heading_rad, yaw_rate_ff_rad_s=sp.yaw_rate_ff_rad_s,
            surge_speed_mps=sp.surge_speed_mps, cross_track_error_m=sp.cross_track_error_m,
            along_track_m=sp.along_track_m, los_target_north_m=sp.los_target_north_m,
            los_target_east_m=sp.los_target_east_m, path_leg=sp.path_leg,
            commands_rudder_and_thrust=sp.commands_rudder_and_thrust, rudder_rad=sp.rudder_rad, thrust_n=sp.thrust_n,
            target_s_m=sp.target_s_m, target_speed_mps=sp.target_speed_mps, along_track_error_m=sp.along_track_error_m,
            target_cross_track_m=sp.target_cross_track_m))
        if math.isfinite(sp.los_target_north_m) and t >= self._next_target_s - 1e-9:
            self._next_target_s = t + TARGET_PERIOD_S
            self.pub_target.publish(target_message(self._target_cdr, sec, nanosec, sp.los_target_north_m,
                                                   sp.los_target_east_m, sp.depth_m))


def main(args=None) -> int:
    """Run the node until Ctrl-C or SIGTERM."""
    return spin_node(GuidanceNode, args)


if __name__ == "__main__":
    sys.exit(main())
