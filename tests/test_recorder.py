"""The recorder: in-process lossless recording, SIGTERM finishes the bag, kill -9 + recover."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from conftest import claim_args
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader

from infante_bag.bag_writer import recover
from infante_bag.recorder_node import RecorderNode
from infante_control.nodes.open_loop_node import OpenLoopNode
from infante_ros.conversions import time_from_ros
from infante_sim.sim_node import SENSOR_QOS, TOPIC_ODOMETRY, SimNode

REPO = Path(__file__).resolve().parent.parent


def rosbags_counts(bag: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    return counts


def sim_params(**kw):
    base = {"duration_s": 5.0, "wait_for_subscribers": 2, "initial_depth_m": 10.0}
    base.update(kw)
    return [Parameter(k, value=v) for k, v in base.items()]


def test_in_process_recording_loses_nothing(ros, tmp_path):
    recorder = ros.add(RecorderNode(bag=str(tmp_path / "bag"), context=ros.context))
    ros.add(OpenLoopNode(context=ros.context, parameter_overrides=[Parameter("rudder_rad", value=0.1)]))
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=sim_params()))
    assert ros.spin_until(lambda: sim.finished, 60)
    ros.spin_until(lambda: recorder.received["/infante/actuator_command"] >= 51, 5)
    recorder.close()
    counts = rosbags_counts(tmp_path / "bag")
    # 5 s at 0.01 s: 501 samples of each sensor topic; 51 commands at 0.1 s
    assert counts["/infante/odometry"] == 501
    assert counts["/infante/depth"] == 501
    assert counts["/infante/actuator_state"] == 501
    assert counts["/infante/actuator_command"] == 51
    assert counts["/clock"] == 501


def _start_recorder(bag: Path, domain: int) -> subprocess.Popen:
    """A recorder process flushing every 0.25 s wall, with chunks too large (64 MiB) to ever fill
    in these runs: whatever reaches the file before a kill got there by the flush timer alone."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    claim, fds = claim_args(domain)
    return subprocess.Popen([sys.executable, str(REPO / "scripts" / "start_node.py"), "recorder",
                             "--param", f"bag:={bag}", "--param", "flush_period_s:=0.25",
                             "--param", f"chunk_size_bytes:={64 << 20}", *claim],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, pass_fds=fds)


def _paced_run(ros, seconds_before: float, proc: subprocess.Popen):
    """Paced sim (RTF 5) + open loop in this process; returns [(wall, stamp)] of published odometry.

    The simulator starts once odometry has three subscribers: this listener, the open loop and the
    recorder process (which looks for a second stack on the domain first, a second or two)."""
    seen = []
    listener = ros.add(Node("stamp_listener", context=ros.context))
    listener.create_subscription(Odometry, TOPIC_ODOMETRY,
                                 lambda m: seen.append((time.monotonic(), time_from_ros(m.header.stamp))),
                                 SENSOR_QOS)
    ros.add(OpenLoopNode(context=ros.context))
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=sim_params(
        mode="paced", real_time_factor=5.0, duration_s=0.0, wait_for_subscribers=3, start_settle_s=1.0)))
    assert ros.spin_until(lambda: sim.started, 30), "recorder process never subscribed"
    ros.spin_until(lambda: False, seconds_before)
    return seen


def test_sigterm_finishes_the_bag(ros, tmp_path):
    proc = _start_recorder(tmp_path / "term", ros.domain_id)
    try:
        seen = _paced_run(ros, 2.0, proc)
        sim = next(n for n in ros.nodes if isinstance(n, SimNode))
        sim.finished = True  # no new samples: what is asked is that the bag keeps what was sent
        # at once, with no time for the recorder to catch up: it takes what DDS has delivered before it
        # finishes (spin_node's drain), so a recorder behind on a loaded machine loses nothing
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert "bag finished" in out, out
    assert (tmp_path / "term" / "metadata.yaml").is_file()
    counts = rosbags_counts(tmp_path / "term")
    assert counts["/infante/odometry"] >= len(seen)  # every sample this process's listener saw, and more


def test_kill_minus_9_then_recover_keeps_all_but_the_last_second(ros, tmp_path):
    proc = _start_recorder(tmp_path / "killed", ros.domain_id)
    try:
        seen = _paced_run(ros, 3.0, proc)
        kill_wall = time.monotonic()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        proc.kill()
    assert not (tmp_path / "killed" / "metadata.yaml").exists()
    result = recover(tmp_path / "killed" / "killed_0.mcap", tmp_path / "recovered")
    counts = rosbags_counts(tmp_path / "recovered")
    assert counts == {k: v for k, v in result["topics"].items()}
    from infante_bag.bag_reader import load_series

    recovered_last = load_series(tmp_path / "recovered").odometry["t"].max()
    published_a_second_before = max(stamp for wall, stamp in seen if wall <= kill_wall - 1.0)
    assert recovered_last >= published_a_second_before


def test_lockstep_bags_are_logged_at_the_header_stamps(ros, tmp_path):
    """Every stamped message of a lockstep run has log time = its header stamp (/clock: its time),
    so ros2 bag play, Foxglove and PlotJuggler align the signals; rosbags still reads them all."""
    import dataclasses

    from infante_bag.bag_reader import read_messages
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=10.0)
    run_in_process(scenario, "mpc", tmp_path / "b", domain_id=ros.domain_id)
    total, equal = 0, 0
    for item in read_messages(tmp_path / "b"):
        if item.topic == "/clock":
            stamp = item.message.clock
        elif item.topic in ("/tf", "/tf_static"):
            stamp = item.message.transforms[0].header.stamp
        else:
            stamp = item.message.header.stamp
        total += 1
        equal += item.log_time_ns == stamp.sec * 1_000_000_000 + stamp.nanosec
    # 100 Hz sensors, /tf and clock; 10 Hz control and speed log; the path and /tf_static; the viewers'
    # LOS target at 2 Hz, MPC prediction at 1 Hz and the vehicle's marker (once in 10 s)
    assert total == 5 * 1001 + 4 * 101 + 2 + 21 + 11 + 1 and equal == total
    counts = rosbags_counts(tmp_path / "b")
    assert sum(counts.values()) == total


def test_bag_sizes_per_second_of_mission_at_the_default_level_and_at_19(ros, tmp_path):
    """zstd level 3 by default: 27.1 KB/s over the 600 s demo with /tf (0.28 ms of CPU per second
    of mission); level 19 keeps the old 24.7 KB/s figure (<= 25 KB/s) for 70 times the CPU. Here
    over 60 s; the messages' own bytes are more than three times the compressed bag."""
    import dataclasses

    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=60.0)
    run_in_process(scenario, "gs", tmp_path / "z", domain_id=ros.domain_id)
    run_in_process(scenario, "gs", tmp_path / "z19", domain_id=ros.domain_id, compression="zstd:19")
    zstd = (tmp_path / "z" / "z_0.mcap").stat().st_size
    zstd19 = (tmp_path / "z19" / "z19_0.mcap").stat().st_size
    assert zstd / 60.0 <= 28_500, zstd
    assert zstd19 / 60.0 <= 25_000, zstd19
    assert zstd19 < zstd  # the level reached the compressor
    from mcap.reader import make_reader

    with open(tmp_path / "z" / "z_0.mcap", "rb") as stream:  # the messages' own bytes, uncompressed
        payload = sum(len(message.data) for _, _, message in make_reader(stream).iter_messages())
    assert payload > 3 * zstd
    assert rosbags_counts(tmp_path / "z") == rosbags_counts(tmp_path / "z19")


def test_the_bags_carry_the_transform_tree_with_jazzys_type_hash(ros, tmp_path):
    """/tf (odom -> base_link with every odometry sample, its pose) and /tf_static (base_link ->
    base_link_frd, odom -> odom_ned): tf2_msgs/msg/TFMessage's RIHS01 hash in the bag is Jazzy's own,
    as rosbags' Jazzy typestore computes it, so Foxglove, RViz and ros2 bag place the vehicle."""
    import dataclasses

    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore

    from infante_bag.bag_reader import read_messages
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=5.0)
    run_in_process(scenario, "gs", tmp_path / "b", domain_id=ros.domain_id)
    jazzy = get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage")
    with open(tmp_path / "b" / "b_0.mcap", "rb") as stream:
        channels = {c.topic: c for c in make_reader(stream).get_summary().channels.values()}
    assert channels["/tf"].metadata["topic_type_hash"] == jazzy == channels["/tf_static"].metadata["topic_type_hash"]
    odometry, tf, static = {}, {}, []
    for item in read_messages(tmp_path / "b", topics=["/infante/odometry", "/tf", "/tf_static"]):
        if item.topic == "/tf_static":
            static.append(item.message)
            continue
        m = item.message
        stamp = (m.header.stamp if item.topic == "/infante/odometry" else m.transforms[0].header.stamp)
        key = (stamp.sec, stamp.nanosec)
        if item.topic == "/tf":
            (t,) = m.transforms
            assert (t.header.frame_id, t.child_frame_id) == ("odom", "base_link")
            tf[key] = (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z,
                       t.transform.rotation.w)
        else:
            p = m.pose.pose
            odometry[key] = (p.position.x, p.position.y, p.position.z, p.orientation.w)
    assert len(tf) == len(odometry) == 501 and tf == odometry
    assert len(static) == 1
    assert sorted((t.header.frame_id, t.child_frame_id) for t in static[0].transforms) == [
        ("base_link", "base_link_frd"), ("odom", "odom_ned")]


def test_a_signal_right_after_a_burst_loses_none_of_it(ros, tmp_path):
    """1500 odometry messages published as fast as this process can, then SIGTERM at once: the recorder
    process takes every message DDS has delivered before it finishes the bag (spin_node's drain). With
    rclpy's own signal handling the context is shut down at the signal and what the executor had not yet
    taken is lost (a lagging recorder's last messages, as the process-per-node missions lost 41)."""
    from infante_ros import topics
    from infante_ros.qos import qos_from_spec

    proc = _start_recorder(tmp_path / "burst", ros.domain_id)
    try:
        node = ros.add(Node("burst_publisher", context=ros.context))
        pub = node.create_publisher(Odometry, topics.ODOMETRY.name, qos_from_spec(topics.ODOMETRY, depth=2000))
        assert ros.spin_until(lambda: pub.get_subscription_count() >= 1, 60), "the recorder never subscribed"
        ros.spin_until(lambda: False, 1.0)  # its other subscriptions match too
        for i in range(1500):
            msg = Odometry()
            msg.header.stamp.sec, msg.header.stamp.nanosec = i // 100, (i % 100) * 10_000_000
            msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
            pub.publish(msg)
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert "bag finished" in out, out
    assert rosbags_counts(tmp_path / "burst")["/infante/odometry"] == 1500


def test_stamped_messages_are_written_in_batches_the_flush_timer_and_close_write(ros, tmp_path):
    """Logged at their stamps, messages wait in a batch of at most PENDING_MESSAGES: the flush timer
    puts what waits in the file (a kill -9 then loses nothing older), close writes the rest; an
    implausible stamp on the way is logged at its receive time, after what came before it."""
    from infante_bag.recorder_node import PENDING_MESSAGES
    from infante_ros.instant_messages import encode_instant, instant_templates

    recorder = ros.add(RecorderNode(bag=str(tmp_path / "bag"), context=ros.context, parameter_overrides=[
        Parameter("log_time", value="stamp"), Parameter("use_sim_time", value=True)]))
    encode = instant_templates(0.0)
    names = ("/clock", "/infante/odometry", "/tf", "/infante/depth", "/infante/actuator_state")

    def instant(k: int, t: float | None = None) -> None:
        messages = encode_instant(encode, ((k * 0.01) if t is None else t,) + (0.5,) * 13, (0.0, 0.0, 0.0, 0.0))
        for name, data in zip(names, messages):
            recorder._on_message(name, data)

    for k in range(10):  # 50 messages: fewer than a batch
        instant(k)
    assert 50 < PENDING_MESSAGES
    recorder._flush()
    recover(tmp_path / "bag" / "bag_0.mcap", tmp_path / "after_flush")
    assert rosbags_counts(tmp_path / "after_flush") == {name: 10 for name in names}
    for k in range(10, 110):
        instant(k)
    instant(110, t=2.0e9)  # 63 years ahead: not a log time
    instant(111)
    recorder.close()
    assert rosbags_counts(tmp_path / "bag") == {name: 112 for name in names}
    assert recorder.implausible_stamps == {name: 1 for name in names}
    from infante_bag.bag_reader import read_messages

    times = [m.log_time_ns for m in read_messages(tmp_path / "bag") if m.topic == "/infante/depth"]
    assert len(times) == 112 and set(times) >= {k * 10_000_000 for k in range(112) if k != 110}


def test_the_series_a_run_keeps_in_memory_are_the_bags(ros, tmp_path):
    """keep_series: the report's topics as the recorder wrote them; load_series from them is load_series
    from the bag, array for array (the demo's report does not read its bags back)."""
    import dataclasses

    import numpy as np

    from infante_bag.bag_reader import load_series
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=8.0)
    result = run_in_process(scenario, "mpc", tmp_path / "b", domain_id=ros.domain_id, keep_series=True)
    assert result.raw is not None and len(result.raw["/infante/odometry"].data) == 801
    from_bag, from_memory = load_series(tmp_path / "b"), load_series(tmp_path / "b", raw=result.raw)
    for table in ("odometry", "setpoint", "command", "actuators", "status"):
        a, b = getattr(from_bag, table), getattr(from_memory, table)
        assert a.keys() == b.keys() and len(a["t"]) > 70, table
        for name in a:
            assert np.array_equal(a[name], b[name]) if a[name].dtype == object else \
                np.array_equal(a[name], b[name], equal_nan=True), (table, name)
    assert np.array_equal(from_bag.path_xy_ned, from_memory.path_xy_ned)
    assert run_in_process(scenario, "gs", tmp_path / "c", domain_id=ros.domain_id).raw is None  # not asked


def test_a_recorder_keeps_no_more_than_it_is_allowed(ros, tmp_path):
    from infante_ros.instant_messages import encode_instant, instant_templates

    recorder = ros.add(RecorderNode(bag=str(tmp_path / "bag"), context=ros.context, parameter_overrides=[
        Parameter("log_time", value="stamp"), Parameter("use_sim_time", value=True)]))
    recorder.keep(["/infante/odometry"], max_bytes=100 * 724)
    encode = instant_templates(0.0)
    for k in range(99):
        recorder._on_message("/infante/odometry", encode_instant(encode, (k * 0.01,) + (0.5,) * 13, (0.0,) * 4)[1])
    recorder._flush()
    assert len(recorder.kept["/infante/odometry"].data) == 99
    for k in range(99, 200):
        recorder._on_message("/infante/odometry", encode_instant(encode, (k * 0.01,) + (0.5,) * 13, (0.0,) * 4)[1])
    recorder.close()
    assert recorder.kept is None and rosbags_counts(tmp_path / "bag") == {"/infante/odometry": 200}
