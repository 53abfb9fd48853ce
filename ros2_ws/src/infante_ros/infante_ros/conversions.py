"""Typed core samples <-> ROS messages, in ``*_to_ros`` / ``*_from_ros`` pairs. Nothing else.

Frames: the core is NED/FRD; ``nav_msgs/Odometry`` is REP 103/105: the pose of ``base_link``
(FLU) in ``odom`` (ENU), twist in ``base_link``. Every frame operation is in
:mod:`infante_core.frames`; this module only moves fields.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Point, PoseStamped, TransformStamped, TwistStamped, TwistWithCovarianceStamped
from infante_core.errors import InfanteError, InputError
from infante_core.frames import (
    BODY_FRAME,
    BODY_FRD_FRAME,
    ENU_TO_NED_QUATERNION,
    FLU_TO_FRD_QUATERNION,
    WORLD_FRAME,
    WORLD_NED_FRAME,
    enu_to_ned,
    euler_enu_to_ned,
    euler_from_quaternion,
    euler_ned_to_enu,
    flu_to_frd,
    frd_to_flu,
    ned_to_enu,
    quaternion_from_euler,
)
from infante_core.samples import ActuatorSample, DepthSample, OdometrySample, WaterVelocitySample
from nav_msgs.msg import Odometry, Path
from sensor_msgs.msg import FluidPressure, Imu, NavSatFix, NavSatStatus
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker

from infante_msgs.msg import ActuatorCommand, ControllerStatus, DepthStamped, GuidanceSetpoint


class OdometryError(InfanteError, ValueError):
    """An odometry message that cannot be used; the message names the field."""


def time_to_ros(seconds: float) -> TimeMsg:
    """Sim time [s] -> ``builtin_interfaces/Time``, rounded to the nanosecond."""
    total = round(seconds * 1e9)
    return TimeMsg(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)


def time_from_ros(stamp: TimeMsg) -> float:
    """``builtin_interfaces/Time`` -> sim time [s]."""
    return stamp.sec + stamp.nanosec * 1e-9


def _stamp_into(stamp: TimeMsg, seconds: float) -> None:
    total = round(seconds * 1e9)
    stamp.sec, stamp.nanosec = total // 1_000_000_000, total % 1_000_000_000


def odometry_to_ros(sample: OdometrySample, out: Odometry | None = None) -> Odometry:
    """A NED/FRD navigation sample -> ``nav_msgs/Odometry`` (ENU/FLU, ``odom`` -> ``base_link``).

    ``out``: a message to fill in place (a publisher at 100 Hz reuses one: building a message
    costs more than filling one); every field this function sets is set again.
    """
    msg = out if out is not None else Odometry()
    _stamp_into(msg.header.stamp, sample.time)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = BODY_FRAME
    pos = msg.pose.pose.position
    pos.x, pos.y, pos.z = ned_to_enu((sample.x, sample.y, sample.z))
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = quaternion_from_euler(*euler_ned_to_enu(sample.phi, sample.theta, sample.psi))
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = frd_to_flu((sample.u, sample.v, sample.w))
    t.angular.x, t.angular.y, t.angular.z = frd_to_flu((sample.p, sample.q, sample.r))
    return msg


#: The fields odometry_from_fields checks, in its arguments' order (the names its errors give).
ODOMETRY_FIELDS = ("pose.position.x", "pose.position.y", "pose.position.z", "pose.orientation.x",
                   "pose.orientation.y", "pose.orientation.z", "pose.orientation.w", "twist.linear.x",
                   "twist.linear.y", "twist.linear.z", "twist.angular.x", "twist.angular.y", "twist.angular.z")


def odometry_from_ros(msg: Odometry) -> OdometrySample:
    """``nav_msgs/Odometry`` (ENU/FLU) -> a NED/FRD navigation sample.

    Raises
    ------
    OdometryError
        Naming the first non-finite field, or a zero quaternion.
    """
    p = msg.pose.pose.position
    o = msg.pose.pose.orientation
    lin = msg.twist.twist.linear
    ang = msg.twist.twist.angular
    return odometry_from_fields(time_from_ros(msg.header.stamp), p.x, p.y, p.z, o.x, o.y, o.z, o.w,
                                lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)


def odometry_from_fields(time: float, *fields: float) -> OdometrySample:
    """:func:`odometry_from_ros` of the message's 13 fields (:data:`ODOMETRY_FIELDS`' order) at ``time`` [s].

    Position ENU [m], orientation quaternion (x, y, z, w) of ``base_link`` (FLU) in ``odom``,
    linear [m/s] and angular [rad/s] velocity in ``base_link``. Raises OdometryError as it does.
    """
    for name, value in zip(ODOMETRY_FIELDS, fields):
        if not math.isfinite(value):
            raise OdometryError(f"odometry field '{name}' is not finite: {value!r}")
    px, py, pz, ox, oy, oz, ow, vx, vy, vz, wx, wy, wz = fields
    try:
        roll, pitch, yaw = euler_from_quaternion(ox, oy, oz, ow)
    except ValueError as exc:
        raise OdometryError(f"odometry field 'pose.orientation': {exc}") from exc
    phi, theta, psi = euler_enu_to_ned(roll, pitch, yaw)
    x, y, z = enu_to_ned((px, py, pz))
    u, v, w = flu_to_frd((vx, vy, vz))
    pr, q, r = flu_to_frd((wx, wy, wz))
    return OdometrySample(time, x, y, z, phi, theta, psi, u, v, w, pr, q, r)


def depth_to_ros(sample: DepthSample, out: DepthStamped | None = None) -> DepthStamped:
    """A depth reading -> ``infante_msgs/DepthStamped`` (frame ``base_link``); ``out``: filled in place."""
    msg = out if out is not None else DepthStamped()
    _stamp_into(msg.header.stamp, sample.time)
    msg.header.frame_id = BODY_FRAME
    msg.depth_m = float(sample.depth_m)
    msg.variance_m2 = float(sample.variance_m2)
    return msg


def depth_from_ros(msg: DepthStamped) -> DepthSample:
    """``infante_msgs/DepthStamped`` -> a depth reading (not validated: see the node)."""
    return DepthSample(time_from_ros(msg.header.stamp), msg.depth_m, msg.variance_m2)


def transform_from_odometry(msg: Odometry, out: TFMessage | None = None) -> TFMessage:
    """``/tf``: the odometry's pose as the transform ``odom`` -> ``base_link`` (ENU/FLU), same stamp.

    ``out``: a one-transform message (one this function made) to fill in place.
    """
    if out is None:
        out = TFMessage(transforms=[TransformStamped()])
    tf = out.transforms[0]
    tf.header.stamp.sec, tf.header.stamp.nanosec = msg.header.stamp.sec, msg.header.stamp.nanosec
    tf.header.frame_id = msg.header.frame_id
    tf.child_frame_id = msg.child_frame_id
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = p.x, p.y, p.z
    r = tf.transform.rotation
    r.x, r.y, r.z, r.w = q.x, q.y, q.z, q.w
    return out


def static_transforms(time: float, in_map: bool = False) -> TFMessage:
    """``/tf_static``: ``base_link`` -> ``base_link_frd`` and ``odom`` -> ``odom_ned`` (REP-156 draft).

    ``in_map``: also ``map`` -> ``odom`` (identity), the root a fleet's vehicles share in one /tf tree
    (each vehicle's ``odom`` then prefixed by :func:`with_vehicle_frames`).
    """
    out = []
    pairs = [(BODY_FRAME, BODY_FRD_FRAME, FLU_TO_FRD_QUATERNION), (WORLD_FRAME, WORLD_NED_FRAME, ENU_TO_NED_QUATERNION)]
    if in_map:
        pairs.append(("map", WORLD_FRAME, (0.0, 0.0, 0.0, 1.0)))
    for parent, child, (x, y, z, w) in pairs:
        tf = TransformStamped()
        tf.header.stamp = time_to_ros(time)
        tf.header.frame_id, tf.child_frame_id = parent, child
        r = tf.transform.rotation
        r.x, r.y, r.z, r.w = x, y, z, w
        out.append(tf)
    return TFMessage(transforms=out)


def water_velocity_to_ros(sample: WaterVelocitySample) -> TwistStamped:
    """Velocity through the water (FRD) -> ``geometry_msgs/TwistStamped`` (FLU, frame ``base_link``)."""
    msg = TwistStamped()
    msg.header.stamp = time_to_ros(sample.time)
    msg.header.frame_id = BODY_FRAME
    lin = msg.twist.linear
    lin.x, lin.y, lin.z = frd_to_flu((sample.u, sample.v, sample.w))
    return msg


def water_velocity_from_ros(msg: TwistStamped) -> WaterVelocitySample:
    """``geometry_msgs/TwistStamped`` (FLU) -> velocity through the water (FRD; not validated: see the node)."""
    lin = msg.twist.linear
    u, v, w = frd_to_flu((lin.x, lin.y, lin.z))  # the FLU <-> FRD flip is its own inverse
    return WaterVelocitySample(time_from_ros(msg.header.stamp), u, v, w)


def command_to_ros(sample: ActuatorSample, out: ActuatorCommand | None = None) -> ActuatorCommand:
    """Fin deflections and thrust -> ``infante_msgs/ActuatorCommand`` (``base_link``); ``out``: filled in place."""
    msg = out if out is not None else ActuatorCommand()
    _stamp_into(msg.header.stamp, sample.time)
    msg.header.frame_id = BODY_FRAME
    msg.bow_plane_rad, msg.stern_plane_rad, msg.rudder_rad, msg.thrust_n = (
        float(sample.bow), float(sample.stern), float(sample.rudder), float(sample.thrust))
    msg.source = sample.source
    return msg


def command_from_ros(msg: ActuatorCommand) -> ActuatorSample:
    """``infante_msgs/ActuatorCommand`` -> fin deflections and thrust (not validated: see the simulator)."""
    return ActuatorSample(time_from_ros(msg.header.stamp), msg.bow_plane_rad, msg.stern_plane_rad, msg.rudder_rad,
                          msg.thrust_n, msg.source)


def status_to_ros(t: float, controller: str, mode: str, solver_status: str, fault_reason: str,
                  saturated: tuple[bool, bool, bool], *, solve_time_us: float, iterations: int,
                  scheduled_speed_mps: float, active_constraints: int, max_slack: float, rejected_inputs: int,
                  late_steps: int, input_age_s: float) -> ControllerStatus:
    """A controller step's account -> ``infante_msgs/ControllerStatus`` (frame ``base_link``) at sim time ``t`` [s].

    ``saturated``: (bow, stern, rudder) at a limit; the rest as the message's fields say.
    """
    msg = ControllerStatus()
    _stamp_into(msg.header.stamp, t)
    msg.header.frame_id = BODY_FRAME
    msg.controller, msg.mode, msg.solver_status, msg.fault_reason = controller, mode, solver_status, fault_reason
    msg.bow_saturated, msg.stern_saturated, msg.rudder_saturated = (bool(v) for v in saturated)
    msg.solve_time_us, msg.iterations = float(solve_time_us), int(iterations)
    msg.scheduled_speed_mps, msg.active_constraints = float(scheduled_speed_mps), int(active_constraints)
    msg.max_slack, msg.rejected_inputs = float(max_slack), int(rejected_inputs)
    msg.late_steps, msg.input_age_s = int(late_steps), float(input_age_s)
    return msg


def setpoint_to_ros(sec: int, nanosec: int, *, depth_profile: str, depth_m: float, pitch_rad: float,
                    heading_rad: float, yaw_rate_ff_rad_s: float, surge_speed_mps: float, cross_track_error_m: float,
                    along_track_m: float, los_target_north_m: float, los_target_east_m: float,
                    path_leg: int, commands_rudder_and_thrust: bool = False, rudder_rad: float = math.nan,
                    thrust_n: float = math.nan, target_s_m: float = math.nan, target_speed_mps: float = math.nan,
                    along_track_error_m: float = math.nan, target_cross_track_m: float = math.nan) -> GuidanceSetpoint:
    """Guidance's setpoint -> ``infante_msgs/GuidanceSetpoint`` (frame ``odom``, the path's and the odometry's).

    Stamped (sec, nanosec) as given: the odometry's stamp it answers, to the nanosecond.
    """
    msg = GuidanceSetpoint()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.header.frame_id = WORLD_FRAME
    msg.depth_m, msg.pitch_rad, msg.heading_rad = float(depth_m), float(pitch_rad), float(heading_rad)
    msg.yaw_rate_ff_rad_s, msg.surge_speed_mps = float(yaw_rate_ff_rad_s), float(surge_speed_mps)
    msg.cross_track_error_m, msg.along_track_m = float(cross_track_error_m), float(along_track_m)
    msg.depth_profile = depth_profile
    msg.los_target_north_m, msg.los_target_east_m = float(los_target_north_m), float(los_target_east_m)
    msg.path_leg = int(path_leg)
    msg.commands_rudder_and_thrust = bool(commands_rudder_and_thrust)
    msg.rudder_rad, msg.thrust_n = float(rudder_rad), float(thrust_n)
    msg.target_s_m, msg.target_speed_mps = float(target_s_m), float(target_speed_mps)
    msg.along_track_error_m, msg.target_cross_track_m = float(along_track_error_m), float(target_cross_track_m)
    return msg


def path_to_ros(time: float, points_ned: list[tuple[float, float, float]],
                point_times: list[float] | None = None) -> Path:
    """A path of NED points [m] -> ``nav_msgs/Path`` in ``odom`` (ENU), identity orientations.

    ``point_times`` [s of sim time], one per point, stamps each pose with when the vehicle is
    there (a prediction along its horizon); without them every pose carries ``time``.
    """
    if point_times is not None and len(point_times) != len(points_ned):
        raise InputError(f"point_times has {len(point_times)} entries for {len(points_ned)} points")
    msg = Path()
    msg.header.stamp = time_to_ros(time)
    msg.header.frame_id = WORLD_FRAME
    for k, point in enumerate(points_ned):
        pose = PoseStamped()
        pose.header.frame_id = WORLD_FRAME
        pose.header.stamp = msg.header.stamp if point_times is None else time_to_ros(point_times[k])
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = ned_to_enu(point)
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def target_marker_to_ros(stamp, north: float, east: float, down: float) -> Marker:
    """The LOS aim point, NED [m] -> a red 1 m sphere ``visualization_msgs/Marker`` in ``odom`` (ENU)."""
    msg = Marker()
    msg.header.stamp = stamp
    msg.header.frame_id = WORLD_FRAME
    msg.ns, msg.id, msg.type, msg.action = "los_target", 0, Marker.SPHERE, Marker.ADD
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = ned_to_enu((north, east, down))
    msg.pose.orientation.w = 1.0
    msg.scale.x = msg.scale.y = msg.scale.z = 1.0
    msg.color.r, msg.color.g, msg.color.b, msg.color.a = 0.9, 0.1, 0.1, 1.0
    return msg


def vehicle_marker_to_ros(stamp, triangles_flu: list[tuple[float, float, float]]) -> Marker:
    """The hull mesh (``base_link`` FLU vertices, three per triangle) [m] -> a TRIANGLE_LIST Marker.

    Locked to ``base_link``: it moves with the vehicle's transform.
    """
    msg = Marker()
    msg.header.stamp = stamp
    msg.header.frame_id = BODY_FRAME
    msg.ns, msg.id, msg.type, msg.action = "infante", 0, Marker.TRIANGLE_LIST, Marker.ADD
    msg.pose.orientation.w = 1.0
    msg.scale.x = msg.scale.y = msg.scale.z = 1.0
    msg.color.r, msg.color.g, msg.color.b, msg.color.a = 1.0, 0.78, 0.0, 1.0
    msg.frame_locked = True
    msg.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in triangles_flu]
    return msg


def path_from_ros(msg: Path) -> list[tuple[float, float, float]]:
    """``nav_msgs/Path`` (ENU) -> its points in NED [m]."""
    return [enu_to_ned((ps.pose.position.x, ps.pose.position.y, ps.pose.position.z)) for ps in msg.poses]


# ---------------------------------------------------------------- navigation sensors (issue 25)
#: NED/FRD -> ENU/FLU on a 6x6 covariance is a signed permutation T (T C T'): output axis i is
#: sign[i] x input axis source[i]. Pose: position NED -> ENU swaps north and east and flips down;
#: Euler (roll, pitch, yaw) NED -> ENU flips pitch and yaw (yaw_enu = pi/2 - psi). Twist: a body
#: vector FRD -> FLU flips y and z, linear and angular alike.
_POSE_AXES = ((1, 0, 2, 3, 4, 5), (1.0, 1.0, -1.0, 1.0, -1.0, -1.0))
_TWIST_AXES = ((0, 1, 2, 3, 4, 5), (1.0, -1.0, -1.0, 1.0, -1.0, -1.0))


def _transform_covariance(cov, axes) -> list[float]:
    """T C T' for a 6x6 covariance (nested lists or an array) and a signed permutation T, row-major.

    36 products, no matrix product: this runs with every estimate the navigation node publishes.
    """
    source, sign = axes
    return [sign[i] * sign[j] * float(cov[source[i]][source[j]]) for i in range(6) for j in range(6)]


def pose_covariance_ned_to_enu(cov) -> list[float]:
    """A 6x6 pose covariance (N, E, D, roll, pitch, yaw NED) -> ROS's 36 (x, y, z ENU, rotations about x, y, z)."""
    return _transform_covariance(cov, _POSE_AXES)


def twist_covariance_frd_to_flu(cov) -> list[float]:
    """A 6x6 body twist covariance (u, v, w, p, q, r FRD) -> ROS's 36 (FLU)."""
    return _transform_covariance(cov, _TWIST_AXES)


def estimate_to_ros(sample: OdometrySample, pose_cov_ned, twist_cov_frd, out: Odometry | None = None) -> Odometry:
    """The estimator's navigation solution -> ``nav_msgs/Odometry`` with its covariances (ENU/FLU)."""
    msg = odometry_to_ros(sample, out)
    msg.pose.covariance = pose_covariance_ned_to_enu(pose_cov_ned)
    msg.twist.covariance = twist_covariance_frd_to_flu(twist_cov_frd)
    return msg


def _diagonal9(variances) -> list[float]:
    a, b, c = (float(v) for v in variances)
    return [a, 0.0, 0.0, 0.0, b, 0.0, 0.0, 0.0, c]


def imu_to_ros(time: float, rate_frd, force_frd, euler_ned, rate_variance: float, force_variance: float,
               attitude_variances, out: Imu | None = None) -> Imu:
    """An IMU reading with its AHRS attitude -> ``sensor_msgs/Imu`` (frame ``base_link``, FLU; orientation ENU).

    ``attitude_variances``: (roll, pitch, heading) [rad^2] in NED Euler terms (the same numbers in ENU).
    """
    msg = out if out is not None else Imu()
    _stamp_into(msg.header.stamp, time)
    msg.header.frame_id = BODY_FRAME
    o = msg.orientation
    o.x, o.y, o.z, o.w = quaternion_from_euler(*euler_ned_to_enu(*(float(v) for v in euler_ned)))
    msg.orientation_covariance = _diagonal9(attitude_variances)
    av = msg.angular_velocity
    av.x, av.y, av.z = frd_to_flu(tuple(float(v) for v in rate_frd))
    msg.angular_velocity_covariance = _diagonal9((rate_variance,) * 3)
    la = msg.linear_acceleration
    la.x, la.y, la.z = frd_to_flu(tuple(float(v) for v in force_frd))
    msg.linear_acceleration_covariance = _diagonal9((force_variance,) * 3)
    return msg


def imu_from_ros(msg: Imu) -> tuple[float, tuple, tuple, tuple]:
    """``sensor_msgs/Imu`` -> (time [s], rate FRD [rad/s], specific force FRD [m/s^2], Euler NED [rad]).

    Not validated here (the estimator refuses non-finite values with a counted reason); a zero
    quaternion gives NaN angles.
    """
    o, av, la = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    try:
        euler = euler_enu_to_ned(*euler_from_quaternion(o.x, o.y, o.z, o.w))
    except ValueError:
        euler = (math.nan, math.nan, math.nan)
    return (time_from_ros(msg.header.stamp), flu_to_frd((av.x, av.y, av.z)), flu_to_frd((la.x, la.y, la.z)), euler)


def dvl_to_ros(time: float, velocity_frd, variance: float) -> TwistWithCovarianceStamped:
    """A DVL bottom-track velocity (FRD) -> ``geometry_msgs/TwistWithCovarianceStamped`` (FLU, ``base_link``).

    The angular part is unmeasured: its variances are -1 (REP 145's "not measured"), as a DVL driver sets them.
    """
    msg = TwistWithCovarianceStamped()
    msg.header.stamp = time_to_ros(time)
    msg.header.frame_id = BODY_FRAME
    lin = msg.twist.twist.linear
    lin.x, lin.y, lin.z = frd_to_flu(tuple(float(v) for v in velocity_frd))
    cov = [0.0] * 36
    for i in range(3):
        cov[7 * i] = float(variance)
        cov[7 * (i + 3)] = -1.0
    msg.twist.covariance = cov
    return msg


def dvl_from_ros(msg: TwistWithCovarianceStamped) -> tuple[float, tuple, float | None]:
    """``TwistWithCovarianceStamped`` (FLU) -> (time [s], velocity FRD [m/s], its stated sigma [m/s] or None).

    The sigma is the root of the largest of the linear velocity's three variances (None when none
    is a finite number > 0); the estimator takes the larger of it and its own figure.
    """
    lin = msg.twist.twist.linear
    cov = msg.twist.covariance
    variance = max(float(cov[0]), float(cov[7]), float(cov[14]))
    sigma = math.sqrt(variance) if math.isfinite(variance) and variance > 0 else None
    return time_from_ros(msg.header.stamp), flu_to_frd((lin.x, lin.y, lin.z)), sigma


def pressure_to_ros(time: float, pressure_pa: float, variance_pa2: float) -> FluidPressure:
    """An absolute pressure -> ``sensor_msgs/FluidPressure`` [Pa] (frame ``base_link``)."""
    msg = FluidPressure()
    msg.header.stamp = time_to_ros(time)
    msg.header.frame_id = BODY_FRAME
    msg.fluid_pressure = float(pressure_pa)
    msg.variance = float(variance_pa2)
    return msg


def pressure_from_ros(msg: FluidPressure) -> tuple[float, float, float | None]:
    """``sensor_msgs/FluidPressure`` -> (time [s], pressure [Pa], its stated sigma [Pa] or None).

    The sigma is the root of the message's variance (None unless it is a finite number > 0; 0 is
    "unknown" in sensor_msgs); the estimator takes the larger of it and its own figure.
    """
    variance = float(msg.variance)
    sigma = math.sqrt(variance) if math.isfinite(variance) and variance > 0 else None
    return time_from_ros(msg.header.stamp), float(msg.fluid_pressure), sigma


def gnss_to_ros(time: float, latitude_deg: float, longitude_deg: float, sigma_m: float) -> NavSatFix:
    """A GNSS fix -> ``sensor_msgs/NavSatFix`` (a GPS fix, its ENU covariance diagonal known; no altitude)."""
    msg = NavSatFix()
    msg.header.stamp = time_to_ros(time)
    msg.header.frame_id = BODY_FRAME
    msg.status.status = NavSatStatus.STATUS_FIX
    msg.status.service = NavSatStatus.SERVICE_GPS
    msg.latitude, msg.longitude, msg.altitude = float(latitude_deg), float(longitude_deg), math.nan
    msg.position_covariance = _diagonal9((sigma_m ** 2, sigma_m ** 2, 1.0e6))
    msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
    return msg


def gnss_from_ros(msg: NavSatFix) -> tuple[float, float, float, float | None]:
    """``sensor_msgs/NavSatFix`` -> (time [s], latitude, longitude [deg], sigma [m] or None).

    A fix whose status says "no fix" gives NaN coordinates (the estimator refuses them, counted).
    """
    t = time_from_ros(msg.header.stamp)
    if msg.status.status < NavSatStatus.STATUS_FIX:
        return t, math.nan, math.nan, None
    sigma = None
    if msg.position_covariance_type != NavSatFix.COVARIANCE_TYPE_UNKNOWN:
        var = max(float(msg.position_covariance[0]), float(msg.position_covariance[4]))
        sigma = math.sqrt(var) if math.isfinite(var) and var > 0 else None
    return t, float(msg.latitude), float(msg.longitude), sigma


def with_vehicle_frames(msg, vehicle: str):
    """``msg`` with its frame ids those of ``vehicle`` (``odom`` -> ``infante_1/odom``, in place; returned).

    Every ``header.frame_id`` and ``child_frame_id`` of the message, of a TFMessage's transforms and of
    a Path's poses (:func:`infante_ros.topics.vehicle_frame`; ``map`` is shared). The default vehicle
    ('') keeps every frame as it is, so a single-vehicle stack is unchanged.
    """
    from infante_ros.topics import vehicle_frame

    if not vehicle:
        return msg
    for part in (msg, *getattr(msg, "transforms", ()), *getattr(msg, "poses", ())):
        header = getattr(part, "header", None)
        if header is not None:
            header.frame_id = vehicle_frame(header.frame_id, vehicle)
        if hasattr(part, "child_frame_id"):
            part.child_frame_id = vehicle_frame(part.child_frame_id, vehicle)
    return msg
