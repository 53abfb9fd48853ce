"""Navigation through ROS (issue 25): the simulator's sensors, the estimator node, the controllers
flying on its odometry; the bag carries every sensor and the truth; hostile inputs are refused."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from infante_missions.scenario import load_scenario
from infante_missions.stack import run_in_process
from infante_ros import topics

_BAGS: dict = {}


def _nav_bag(ros, tmp_path_factory, name="nav_pressure_outliers", controller="mpc"):
    """One lockstep run through ROS with its bag, once per module."""
    if name not in _BAGS:
        bag = tmp_path_factory.mktemp("nav") / "bag"
        result = run_in_process(load_scenario(name), controller, bag, domain_id=ros.domain_id)
        _BAGS[name] = (result, bag)
    return _BAGS[name]


def test_the_stack_flies_on_the_estimate_and_the_bag_has_every_sensor_and_the_truth(ros, tmp_path_factory):
    from infante_bag.bag_reader import load_series

    result, bag = _nav_bag(ros, tmp_path_factory)
    assert result.completed, result.stop_reason
    counts = result.recorded
    assert counts[topics.IMU.name] == counts[topics.GROUND_TRUTH.name] == counts[topics.ODOMETRY.name] == 12001
    assert counts[topics.DVL.name] == 601 and counts[topics.PRESSURE.name] == 1201
    assert counts[topics.GNSS.name] == 0  # at 15 m the antenna is under water
    series = load_series(bag)
    truth, est = series.ground_truth, series.odometry
    assert np.array_equal(truth["t"], est["t"])
    # the truth and the estimate differ (the estimate is not the truth relabelled), by what navigation allows
    horizontal = np.hypot(est["x"] - truth["x"], est["y"] - truth["y"])
    assert 0.01 < np.max(horizontal) < 5.0
    # the burst of ten readings 5 m deep (t = 60 s) never reached the depth estimate: the gate took them out
    burst = (est["t"] >= 59.0) & (est["t"] <= 65.0)
    assert np.max(np.abs(est["z"] - truth["z"])[burst]) < 0.05
    assert np.max(np.abs(truth["z"] - 15.0)) < 0.05


def test_the_ros_run_gives_the_pure_cores_navigation(ros, tmp_path_factory):
    """The same scenario on the pure core and through ROS: the same sensors (same seeds), the same
    filter; the figures agree (the ROS run's NEES reads the messages' block-diagonal covariance)."""
    from infante_missions.campaign import run_scenario_core
    from infante_missions.report import bag_metrics

    _, bag = _nav_bag(ros, tmp_path_factory)
    core_run = run_scenario_core(load_scenario("nav_pressure_outliers"), "mpc")
    core = core_run["navigation"]
    from infante_control.guidance.core import build_guidance

    ros_metrics, _ = bag_metrics(bag, 0.4363, build_guidance(load_scenario("nav_pressure_outliers").guidance).path)
    for key in ("depth_error_rms_m", "heading_error_rms_deg", "horizontal_error_final_m", "drift_final_pct"):
        assert ros_metrics[key] == pytest.approx(core[key], rel=0.1, abs=1e-3), key
    assert ros_metrics["nees_in_band_fraction"] >= 0.85
    # the bag's true cross-track (its truth against the scenario's path) is the core's
    assert ros_metrics["cross_track_rms_m"] == pytest.approx(core_run["metrics"]["cross_track_rms_m"], rel=0.1)


def test_rosbags_decodes_every_navigation_message(ros, tmp_path_factory):
    from rosbags.highlevel import AnyReader

    _, bag = _nav_bag(ros, tmp_path_factory)
    wanted = {topics.IMU.name, topics.DVL.name, topics.PRESSURE.name, topics.GROUND_TRUTH.name}
    seen: dict[str, int] = {}
    deep = 0
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        for connection, _, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            seen[connection.topic] = seen.get(connection.topic, 0) + 1
            if connection.topic == topics.PRESSURE.name:
                # 15 m of sea water plus the atmosphere, in Pa; the ten outliers 5 m deeper
                deep += msg.fluid_pressure > 2.9e5
                assert 2.45e5 < msg.fluid_pressure < 2.6e5 or 2.95e5 < msg.fluid_pressure < 3.1e5
            if connection.topic == topics.IMU.name:
                assert msg.header.frame_id == "base_link" and msg.linear_acceleration.z == pytest.approx(9.81, abs=0.2)
    assert deep == 10
    assert seen == {topics.IMU.name: 12001, topics.DVL.name: 601, topics.PRESSURE.name: 1201,
                    topics.GROUND_TRUTH.name: 12001}


def test_a_second_imu_publisher_stops_the_run_naming_it(ros, tmp_path):
    from rclpy.node import Node
    from sensor_msgs.msg import Imu

    from infante_ros.qos import qos_from_spec

    foe = ros.add(Node("foe", context=ros.context))
    foe.create_publisher(Imu, topics.IMU.name, qos_from_spec(topics.IMU))
    scenario = dataclasses.replace(load_scenario("nav_pressure_outliers"), duration_s=600.0)
    result = run_in_process(scenario, "gs", tmp_path / "b", domain_id=ros.domain_id)
    # the estimator's guard (DDS's matched count) or the simulator's look at the graph: either names it
    assert not result.completed and "publishers" in result.stop_reason and "/infante/imu" in result.stop_reason
    assert "/foe" in result.stop_reason


# ---------------------------------------------------------------- the node, attacked
def _imu(t, frame="base_link", rate=(0.0, 0.0, 0.0), quaternion=(0.0, 0.0, 0.7071068, 0.7071068)):
    from sensor_msgs.msg import Imu

    from infante_ros.conversions import time_to_ros

    msg = Imu()
    msg.header.stamp = time_to_ros(t) if t >= 0 else msg.header.stamp
    msg.header.frame_id = frame
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = quaternion
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = rate
    msg.linear_acceleration.z = 9.81
    return msg


@pytest.fixture
def nav_node(ros):
    from infante_nav.nav_node import NavNode
    from rclpy.parameter import Parameter

    node = ros.add(NavNode(context=ros.context, parameter_overrides=[Parameter("initial_depth_m", value=10.0)]))
    published = []
    node.pub_odom.publish = published.append  # what would go out
    node.published_messages = published
    return node


def test_the_nav_node_starts_on_the_first_imu_reading_and_publishes_a_finite_estimate(nav_node):
    nav_node._on_imu(_imu(0.0))
    nav_node._on_imu(_imu(0.01))
    assert len(nav_node.published_messages) == 2 and nav_node.refused == 0
    msg = nav_node.published_messages[-1]
    assert msg.header.frame_id == "odom" and msg.child_frame_id == "base_link"
    assert msg.pose.pose.position.z == pytest.approx(-10.0, abs=1e-6)
    assert all(math.isfinite(v) for v in msg.pose.covariance) and msg.pose.covariance[0] > 0


@pytest.mark.parametrize("attack, needle", [
    (lambda n: n._on_imu(_imu(0.02, rate=(math.nan, 0.0, 0.0))), "IMU reading must be finite"),
    (lambda n: n._on_imu(_imu(5.0e6)), "ahead of the filter's"),
    (lambda n: n._on_imu(_imu(3.0e9)), "ahead of the clock"),
    (lambda n: n._on_imu(_imu(0.02, frame="camera")), "frame_id 'camera'"),
    (lambda n: n._on_imu(_imu(0.005)), "before the filter's"),
    (lambda n: n._on_dvl(_dvl(0.02, math.inf)), "DVL velocity must be 3 finite numbers"),
    (lambda n: n._on_dvl(_dvl(0.02, -999999.9)), "is beyond 10 m/s"),
    (lambda n: n._on_imu(_imu(0.02, rate=(0.0, 0.0, 40.0))), "is beyond 10 rad/s"),
    (lambda n: n._on_pressure(_pressure(0.01, -5.0)), "outside (0, 1e8)"),
    (lambda n: n._on_gnss(_fix(0.01, 91.0)), "is not a position"),
])
def test_a_hostile_reading_is_one_counted_refusal_and_the_estimate_stays_finite(nav_node, attack, needle):
    warnings = []
    nav_node._refusal_log = warnings.append
    nav_node._on_imu(_imu(0.0))
    nav_node._on_imu(_imu(0.01))
    attack(nav_node)
    nav_node._on_imu(_imu(0.03))  # a pending reading is judged at its instant
    assert nav_node.refused == 1, warnings
    assert needle in warnings[0]
    x = nav_node.navigator.filter.x
    assert np.isfinite(x).all() and np.isfinite(nav_node.navigator.filter.P).all()
    last = nav_node.published_messages[-1]
    assert all(math.isfinite(v) for v in (last.pose.pose.position.x, last.pose.pose.position.z,
                                          last.twist.twist.linear.x))


def _dvl(t, u):
    from infante_ros.conversions import dvl_to_ros

    return dvl_to_ros(t, (u, 0.0, 0.0), 1e-4)


def _pressure(t, p):
    from infante_ros.conversions import pressure_to_ros

    return pressure_to_ros(t, p, 1.0)


def _fix(t, lat):
    from infante_ros.conversions import gnss_to_ros

    return gnss_to_ros(t, lat, -9.4, 2.5)


def test_the_covariances_go_out_in_ros_frames():
    """ENU/FLU: the north variance becomes y's, down's z's (the cross terms' signs follow the axes)."""
    from infante_ros.conversions import pose_covariance_ned_to_enu, twist_covariance_frd_to_flu

    pose = np.diag([4.0, 9.0, 0.01, 1e-6, 1e-6, 1e-4])
    pose[1, 5] = pose[5, 1] = 1e-3  # east with heading
    enu = np.array(pose_covariance_ned_to_enu(pose)).reshape(6, 6)
    assert enu[0, 0] == 9.0 and enu[1, 1] == 4.0 and enu[2, 2] == 0.01
    assert enu[0, 5] == pytest.approx(-1e-3)  # x = east, yaw_enu = pi/2 - psi
    twist = np.zeros((6, 6))
    twist[0, 1] = twist[1, 0] = 0.5
    flu = np.array(twist_covariance_frd_to_flu(twist)).reshape(6, 6)
    assert flu[0, 1] == -0.5


def test_a_dvl_with_water_track_is_subscribed_and_fused_and_one_without_is_not_listened_for(ros, tmp_path):
    """Told by its sensors file that the DVL gives a water track, the node listens on /infante/dvl_water and
    fuses it (the current in its state); a non-finite one is a counted refusal. Told nothing, it does not
    subscribe: a water-track publisher has no reader to move."""
    import yaml
    from infante_nav.nav_node import NavNode
    from rclpy.parameter import Parameter

    from infante_sim.sensors import default_sensors_file

    document = yaml.safe_load(default_sensors_file().read_text())
    document["sensors"]["dvl"]["water_track_scale_noise"]["value"] = 0.005
    document["sensors"]["dvl"]["water_track_offset_noise"]["value"] = 0.005
    path = tmp_path / "sensors.yaml"
    path.write_text(yaml.safe_dump(document))
    node = ros.add(NavNode(context=ros.context, parameter_overrides=[
        Parameter("initial_depth_m", value=10.0), Parameter("sensors_file", value=str(path))]))
    plain = ros.add(NavNode(context=ros.context, namespace="/infante_2",
                            parameter_overrides=[Parameter("initial_depth_m", value=10.0)]))
    topics = {s.topic_name for s in node.subscriptions}
    assert "/infante/dvl_water" in topics
    assert "/infante_2/dvl_water" not in {s.topic_name for s in plain.subscriptions}
    warnings = []
    node._refusal_log = warnings.append
    node._on_imu(_imu(0.0))
    node._on_dvl_water(_dvl(0.01, 0.0))
    node._on_imu(_imu(0.01))
    assert node.navigator.filter.counts["dvl_water"].fused == 1 and node.refused == 0, warnings
    node._on_dvl_water(_dvl(0.3, math.inf))
    node._on_imu(_imu(0.3))
    assert node.refused == 1 and "water-track velocity must be 3 finite numbers" in warnings[0]
    assert np.isfinite(node.navigator.filter.x).all()
