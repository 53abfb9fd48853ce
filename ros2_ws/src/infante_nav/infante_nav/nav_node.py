"""The INFANTE navigation node: the EKF (:mod:`infante_nav.ekf`) between the sensors and the controllers.

Subscribes ``/infante/imu`` (sensor_msgs/Imu with the AHRS attitude), ``/infante/dvl``
(geometry_msgs/TwistWithCovarianceStamped, bottom track), ``/infante/pressure``
(sensor_msgs/FluidPressure [Pa]) and ``/infante/gnss`` (sensor_msgs/NavSatFix). Publishes the
estimate on ``/infante/odometry`` (nav_msgs/Odometry, ENU/FLU, with the filter's covariances),
its depth on ``/infante/depth`` (with its variance) and ``odom -> base_link`` on ``/tf``
(REP 105: the estimator owns it), one of each per IMU reading.

Each IMU reading closes an instant: the filter predicts to its stamp, fuses the AHRS heading and
the aiding readings of that instant (a DVL, pressure or GNSS reading that came before its IMU
reading waits for it), then publishes. Input hygiene, as in the other nodes: a reading with a
stamp that is not a sim time, far ahead of the clock or older than the filter's instant, with a
frame_id other than ``base_link``, or with a non-finite value is refused, counted and logged
(one token bucket); none of them raises. The filter's own Mahalanobis gates reject the outliers
(counted per sensor). The filter starts at the first IMU reading, from the parameters' position
(known to ``initial_position_sigma_m``; the depth from a pressure reading if one came
first), the first DVL velocity if one came (else the parameters' speed) and the AHRS heading.
Parameters are read-only while it runs.
"""

from __future__ import annotations

import functools
import math
import sys

from geometry_msgs.msg import TwistWithCovarianceStamped
from infante_core.frames import BODY_FRAME
from infante_core.samples import DepthSample
from infante_core.stamps import RefusalLog, StampGate
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import FluidPressure, Imu, NavSatFix
from tf2_msgs.msg import TFMessage

from infante_msgs.msg import DepthStamped
from infante_nav.ekf import DEFAULT_GATES, FilterNoise, GateSettings
from infante_nav.navigator import Navigator
from infante_ros import topics
from infante_ros.conversions import (
    depth_to_ros,
    dvl_from_ros,
    estimate_to_ros,
    gnss_from_ros,
    imu_from_ros,
    pressure_from_ros,
    transform_from_odometry,
    with_vehicle_frames,
)
from infante_ros.parameters import float_range, guard_parameters, load_from_parameter, text
from infante_ros.publisher_guard import PublisherGuard, refresh_sim_clock
from infante_ros.qos import qos_from_spec
from infante_ros.spin import spin_node
from infante_ros.topics import vehicle_frame
from infante_ros.vehicle import vehicle_of
from infante_sim.sensors import load_sensor_parameters

#: Aiding readings held for the IMU reading of their instant, at most (beyond: refused, counted).
MAX_PENDING = 200
SENSORS = ("dvl", "dvl_water", "pressure", "gnss")


class NavNode(Node):
    """Thin ROS shell of :class:`infante_nav.navigator.Navigator`."""

    def __init__(self, **kwargs):
        super().__init__("infante_nav", **kwargs)
        # its vehicle: the default one (/infante/...) in the root namespace, else its namespace's (/infante_1/...)
        self.vehicle = vehicle_of(self)
        dp = self.declare_parameter
        dp("sensors_file", "", text("the sensor figures the filter is tuned to (YAML); empty = infante_sim's"))
        dp("initial_north_m", 0.0, float_range("the start's position, north [m]", -1e6, 1e6))
        dp("initial_east_m", 0.0, float_range("the start's position, east [m]", -1e6, 1e6))
        dp("initial_depth_m", 0.0, float_range("the start's depth [m]", -10.0, 12000.0))
        dp("initial_position_sigma_m", 1.0, float_range("how well the start is known, per axis [m]", 0.01, 1000.0))
        dp("initial_speed_mps", 2.0, float_range("forward speed to start from without a DVL reading [m/s]",
                                                 -5.0, 5.0))
        for sensor, gate in DEFAULT_GATES.items():
            dp(f"{sensor}_rejection_threshold", gate.threshold, float_range(
                f"{sensor}: Mahalanobis gate [standard deviations] (robot_localization's *_rejection_threshold)",
                0.1, 1e9))
            dp(f"{sensor}_reacquire_span_s", gate.reacquire_span_s, float_range(
                f"{sensor}: sim time of rejected readings that agree with each other before the filter takes "
                "the sensor again [s]", 0.01, 1e6))
        gp = self.get_parameter
        sensors = load_from_parameter(self, "sensors_file", load_sensor_parameters)
        self.noise = FilterNoise.from_sensor_parameters(sensors)
        self.datum = (sensors.gnss.datum_latitude, sensors.gnss.datum_longitude)
        self.gates = {s: GateSettings(gp(f"{s}_rejection_threshold").value, gp(f"{s}_reacquire_span_s").value)
                      for s in DEFAULT_GATES}
        self.start = (gp("initial_north_m").value, gp("initial_east_m").value, gp("initial_depth_m").value)
        self.start_sigma = gp("initial_position_sigma_m").value
        self.start_speed = gp("initial_speed_mps").value
        self.navigator: Navigator | None = None
        self.pending: list[tuple[float, str, tuple]] = []
        self.last_dvl: tuple | None = None
        self.last_pressure: float | None = None
        self.published = 0
        self.refused = 0
        self._gates = {what: StampGate(what) for what in ("imu", *SENSORS)}
        self._refusal_log = RefusalLog(self.get_logger().warning)
        self._messages = {"odometry": Odometry(), "tf": transform_from_odometry(Odometry()), "depth": DepthStamped()}
        self.body_frame = vehicle_frame(BODY_FRAME, self.vehicle)  # what the sensors are mounted in

        # each sensor has one publisher, the vehicle's: a reader that has matched a second one is refused
        # from the intruder's first message (infante_ros.publisher_guard) and the node's run stops naming it
        self.guard = PublisherGuard(self, lambda reason: self.get_logger().error(f"{reason}; navigation stops"))
        self.guard.guard_clock()
        subscribe = self.guard.subscription
        name = functools.partial(topics.resolve, vehicle=self.vehicle)
        subscribe(Imu, name(topics.IMU.name), self._on_imu, qos_from_spec(topics.IMU))  # reliable, deep: every reading
        subscribe(TwistWithCovarianceStamped, name(topics.DVL.name), self._on_dvl, qos_from_spec(topics.DVL))
        if self.noise.current_sigma_mps > 0:  # told its DVL gives a water track: the filter carries the current
            subscribe(TwistWithCovarianceStamped, name(topics.DVL_WATER.name), self._on_dvl_water,
                      qos_from_spec(topics.DVL_WATER))
        subscribe(FluidPressure, name(topics.PRESSURE.name), self._on_pressure, qos_from_spec(topics.PRESSURE))
        subscribe(NavSatFix, name(topics.GNSS.name), self._on_gnss, qos_from_spec(topics.GNSS))
        self.pub_odom = self.create_publisher(Odometry, name(topics.ODOMETRY.name), qos_from_spec(topics.ODOMETRY))
        self.pub_depth = self.create_publisher(DepthStamped, name(topics.DEPTH.name), qos_from_spec(topics.DEPTH))
        self.pub_tf = self.create_publisher(TFMessage, topics.TF.name, qos_from_spec(topics.TF))
        self.get_logger().info("INFANTE navigation ready: EKF on IMU, DVL, pressure, AHRS heading and GNSS")
        guard_parameters(self)

    @property
    def interference(self) -> str:
        """A second publisher on one of the sensors ("" while none): the node's run stops."""
        return self.guard.interference

    # ------------------------------------------------------------------ input hygiene
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _refuse(self, what: str, reason: str) -> None:
        self.refused += 1
        self._refusal_log(f"refused {what}: {reason} (refused {self.refused})")

    def _admissible(self, what: str, stamp: float, frame_id: str) -> bool:
        """The stamp is a sim time not far ahead of the clock, and the frame is one the filter knows."""
        if self._gates[what].refusal(stamp, self._now()) is not None:
            refresh_sim_clock(self)  # judged against the /clock that has arrived, not an older one
        if self._gates[what].refuse(stamp, self._now(), lambda reason: self._refuse(what, reason)):
            return False
        if frame_id != self.body_frame:
            self._refuse(what, f"frame_id {frame_id!r} is not '{self.body_frame}' (the filter knows no other mounting)")
            return False
        return True

    # ------------------------------------------------------------------ inputs
    def _on_imu(self, msg: Imu) -> None:
        t, rate, force, euler = imu_from_ros(msg)
        if not self._admissible("imu", t, msg.header.frame_id):
            return
        if self.navigator is None:
            if not all(math.isfinite(v) for v in (*rate, *force, *euler)):
                self._refuse("imu", f"a field is not finite at stamp {t!r}: the filter cannot start on it")
                return
            velocity = self.last_dvl if self.last_dvl is not None else (self.start_speed, 0.0, 0.0)
            start = list(self.start)
            if self.last_pressure is not None:  # the depth from a pressure reading, when one came first
                start[2] = self.noise.depth_from_pressure(self.last_pressure)
            self.navigator = Navigator(self.noise, self.datum, start, velocity, euler[2], t, self.start_sigma,
                                       gates=self.gates, on_refusal=self._refuse)
        nav = self.navigator
        if not nav.imu(t, rate, force, euler):  # refused (the navigator has told _refuse why)
            return
        due = [p for p in self.pending if p[0] <= nav.filter.time + 1e-9]
        self.pending = [p for p in self.pending if p[0] > nav.filter.time + 1e-9]
        for stamp, sensor, values in due:
            self._fuse(sensor, stamp, values)
        self._publish()

    def _aiding(self, sensor: str, stamp: float, frame_id: str, values: tuple) -> None:
        if not self._admissible(sensor, stamp, frame_id):
            return
        if sensor == "dvl" and self.navigator is None:
            self.last_dvl = values[0]
        if sensor == "pressure" and self.navigator is None and 0.0 < values[0] < 1.0e8:
            self.last_pressure = values[0]
        if self.navigator is not None and stamp <= self.navigator.filter.time + 1e-9:
            self._fuse(sensor, stamp, values)
        elif len(self.pending) < MAX_PENDING:
            self.pending.append((stamp, sensor, values))  # its instant's IMU reading has not come yet
        else:
            self._refuse(sensor, f"{MAX_PENDING} readings already wait for an IMU reading (stamp {stamp:.3f} s)")

    def _fuse(self, sensor: str, stamp: float, values: tuple) -> None:
        nav = self.navigator  # a refusal reaches _refuse through the navigator's on_refusal
        if sensor == "dvl":
            nav.dvl(stamp, values[0], values[1])
        elif sensor == "dvl_water":
            nav.dvl_water(stamp, values[0], values[1])
        elif sensor == "pressure":
            nav.pressure(stamp, values[0], values[1])
        else:
            nav.gnss(stamp, *values)

    def _on_dvl(self, msg: TwistWithCovarianceStamped) -> None:
        t, velocity, sigma = dvl_from_ros(msg)
        self._aiding("dvl", t, msg.header.frame_id, (tuple(velocity), sigma))

    def _on_dvl_water(self, msg: TwistWithCovarianceStamped) -> None:
        t, velocity, sigma = dvl_from_ros(msg)
        self._aiding("dvl_water", t, msg.header.frame_id, (tuple(velocity), sigma))

    def _on_pressure(self, msg: FluidPressure) -> None:
        t, pressure, sigma = pressure_from_ros(msg)
        self._aiding("pressure", t, msg.header.frame_id, (pressure, sigma))

    def _on_gnss(self, msg: NavSatFix) -> None:
        t, lat, lon, sigma = gnss_from_ros(msg)
        self._aiding("gnss", t, msg.header.frame_id, (lat, lon, sigma))

    # ------------------------------------------------------------------ output
    def _publish(self) -> None:
        nav = self.navigator
        pose_cov, twist_cov = nav.pose_twist_covariance()
        sample = nav.odometry()
        framed = functools.partial(with_vehicle_frames, vehicle=self.vehicle)
        odometry = framed(estimate_to_ros(sample, pose_cov, twist_cov, self._messages["odometry"]))
        self.pub_odom.publish(odometry)
        self.pub_tf.publish(framed(transform_from_odometry(odometry, self._messages["tf"])))
        self.pub_depth.publish(framed(depth_to_ros(DepthSample(sample.time, sample.z, float(nav.filter.P[2, 2])),
                                                   self._messages["depth"])))
        self.published += 1

    def counts(self) -> dict:
        """Fused, rejected (gated) and re-acquired readings per sensor; refused inputs."""
        out = {"refused": self.refused, "published": self.published}
        if self.navigator is not None:
            for sensor, c in self.navigator.filter.counts.items():
                out.update({f"{sensor}_fused": c.fused, f"{sensor}_rejected": c.rejected,
                            f"{sensor}_reacquired": c.reacquired})
        return out


def main(args=None) -> int:
    """Run the navigation node until Ctrl-C or SIGTERM."""
    return spin_node(NavNode, args)


if __name__ == "__main__":
    sys.exit(main())
