"""Bags: written by infante_bag, read back by independent readers (rosbags, mcap_ros2)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from infante_bag.bag_reader import load_series, read_messages, summary
from infante_bag.bag_writer import BagError, BagWriter, MessageDefinitions, qos_profile, recover
from infante_msgs.msg import ActuatorCommand, ControllerStatus, DepthStamped, GuidanceSetpoint
from infante_ros.conversions import odometry_to_ros, time_to_ros
from infante_sim.simulator import Measurement

TOPICS = {"/infante/odometry": "nav_msgs/msg/Odometry", "/infante/depth": "infante_msgs/msg/DepthStamped",
          "/infante/actuator_command": "infante_msgs/msg/ActuatorCommand",
          "/infante/setpoint": "infante_msgs/msg/GuidanceSetpoint",
          "/infante/mpc/status": "infante_msgs/msg/ControllerStatus", "/clock": "rosgraph_msgs/msg/Clock"}


def sample_messages(i: int):
    t = i * 0.01
    meas = Measurement(t, (t * 2.0, 1.0, 10.0 + t), (0.0, 0.05, 0.3), (2.0, 0.0, 0.1, 0.0, 0.01, 0.0),
                       10.0 + t, 0.0, (0, 0, 0, 0))
    depth = DepthStamped(depth_m=10.0 + t)
    depth.header.stamp = time_to_ros(t)
    cmd = ActuatorCommand(bow_plane_rad=0.01 * i, stern_plane_rad=-0.1, rudder_rad=0.0, thrust_n=141.6,
                          source="mpc")
    cmd.header.stamp = time_to_ros(t)
    sp = GuidanceSetpoint(depth_m=18.0, heading_rad=0.5, surge_speed_mps=2.0, depth_profile="pulse")
    sp.header.stamp = time_to_ros(t)
    st = ControllerStatus(controller="mpc", mode="tracking", solver_status="solved", solve_time_us=50.0 + i)
    st.header.stamp = time_to_ros(t)
    return {"/infante/odometry": odometry_to_ros(meas.odometry()), "/infante/depth": depth,
            "/infante/actuator_command": cmd, "/infante/setpoint": sp, "/infante/mpc/status": st,
            "/clock": Clock(clock=time_to_ros(t))}


def write_bag(path: Path, n: int = 200, close: bool = True, **kwargs) -> BagWriter:
    writer = BagWriter(path, **kwargs)
    for topic, msgtype in TOPICS.items():
        writer.add_topic(topic, msgtype, [qos_profile("best_effort" if topic == "/clock" else "reliable",
                                                      depth=1 if topic == "/clock" else 10)])
    for i in range(n):
        for topic, msg in sample_messages(i).items():
            writer.write(topic, serialize_message(msg), log_time_ns=i * 10_000_000)
    if close:
        writer.close()
    return writer


def test_the_lean_message_path_writes_the_bytes_mcaps_own_add_message_writes(tmp_path, monkeypatch):
    """BagWriter appends each message to mcap's open chunk itself (no Message object per message): the
    file is byte for byte what mcap's Writer.add_message makes, over several chunks, every channel,
    log times out of order and both flush paths (chunk full, flush timer)."""
    # serialized once: rclpy's CDR leaves its padding bytes as they were in memory
    messages = [[(topic, serialize_message(msg)) for topic, msg in sample_messages(i).items()] for i in range(300)]

    def written(path: Path, chunk_size: int) -> bytes:
        writer = BagWriter(path, chunk_size=chunk_size, wall_clock=lambda: 0.0)
        for topic, msgtype in TOPICS.items():
            writer.add_topic(topic, msgtype)
        for i in range(300):
            for topic, data in messages[i]:
                log_time = (i + (7 if i % 50 == 3 else 0)) * 10_000_000  # a few late and early log times
                writer.write(topic, data, log_time_ns=log_time)
            if i == 120:
                writer.flush()
        writer.close()
        return (path / f"{path.name}_0.mcap").read_bytes()

    for chunk_size in (4096, 768 * 1024):
        lean = written(tmp_path / f"lean{chunk_size}" / "bag", chunk_size)
        with monkeypatch.context() as patch:
            patch.setattr(BagWriter, "_append_messages", _through_add_message)
            own = written(tmp_path / f"own{chunk_size}" / "bag", chunk_size)
        assert lean == own, chunk_size
    assert sum(1 for _ in read_messages(tmp_path / "lean4096" / "bag")) == 300 * len(TOPICS)
    # the recorder's call (a message logged and published at its stamp) writes what write() does with both
    # and so does its batch call, whatever the batches (a chunk may close inside one)
    files = []
    for name in ("write", "stamped", "batch"):
        writer = BagWriter(tmp_path / name / "bag", chunk_size=4096, wall_clock=lambda: 0.0)
        for topic, msgtype in TOPICS.items():
            writer.add_topic(topic, msgtype)
        batch = []
        for i in range(300):
            for topic, data in messages[(i * 7) % 300]:  # stamps out of order
                t = (i * 7) % 300 * 10_000_000
                if name == "write":
                    writer.write(topic, data, t, t)
                elif name == "stamped":
                    writer.write_stamped(writer.topics[topic], data, t)
                else:
                    batch.append((writer.topics[topic], data, t))
                    if len(batch) == 37 or i == 299:
                        writer.write_stamped_batch(batch)
                        batch = []
        writer.close()
        files.append((tmp_path / name / "bag" / "bag_0.mcap").read_bytes())
        assert yaml.safe_load((tmp_path / name / "bag" / "metadata.yaml").read_text())[
            "rosbag2_bagfile_information"]["duration"]["nanoseconds"] == 299 * 10_000_000
    assert files[0] == files[1] == files[2]


def _through_add_message(self, rows):
    """BagWriter._append_messages as mcap's own Writer.add_message does it (and the writer's bookkeeping)."""
    for entry, data, log, publish in rows:
        self._writer.add_message(entry.channel_id, log_time=log, data=data, publish_time=publish, sequence=0)
        entry.count += 1
        self.first_ns = log if self.first_ns is None else min(self.first_ns, log)
        self.last_ns = log if self.last_ns is None else max(self.last_ns, log)


def test_schema_carries_every_dependency():
    schema = MessageDefinitions().schema("nav_msgs/msg/Odometry")
    for dep in ("MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: geometry_msgs/PoseWithCovariance",
                "MSG: geometry_msgs/Pose", "MSG: geometry_msgs/Point", "MSG: geometry_msgs/Quaternion",
                "MSG: geometry_msgs/TwistWithCovariance", "MSG: geometry_msgs/Twist", "MSG: geometry_msgs/Vector3"):
        assert schema.count(dep + "\n") == 1, dep
    assert "=" * 80 + "\nMSG: std_msgs/Header" in schema
    assert MessageDefinitions().type_hash("infante_msgs/msg/ActuatorCommand").startswith("RIHS01_")


def test_schema_text_is_rosbag2s_byte_for_byte():
    """What rosbag2 Jazzy's get_full_text writes for geometry_msgs/msg/PointStamped, assembled here from
    the .msg files: the file as it is; then, sorted by the name as written, each dependency after a
    newline, 80 '=' and 'MSG: <name>', its own dependencies nested after it."""
    defs = MessageDefinitions()
    sep = "\n" + "=" * 80 + "\nMSG: "
    expected = (defs.text("geometry_msgs/msg/PointStamped") + sep + "geometry_msgs/Point\n"
                + defs.text("geometry_msgs/msg/Point") + sep + "std_msgs/Header\n" + defs.text("std_msgs/msg/Header")
                + sep + "builtin_interfaces/Time\n" + defs.text("builtin_interfaces/msg/Time"))
    assert defs.schema("geometry_msgs/msg/PointStamped") == expected
    assert "\n\n" + "=" * 80 in expected  # the blank line rosbag2 leaves before each delimiter


def test_bag_is_read_by_rosbags_anyreader_with_every_message_deserialized(tmp_path):
    from rosbags.highlevel import AnyReader

    write_bag(tmp_path / "run1")
    assert sorted(p.name for p in (tmp_path / "run1").iterdir()) == ["metadata.yaml", "run1_0.mcap"]
    with AnyReader([tmp_path / "run1"]) as reader:
        counts: dict[str, int] = {}
        last = {}
        for connection, _, raw in reader.messages():
            last[connection.topic] = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
    assert counts == {topic: 200 for topic in TOPICS}
    assert last["/infante/actuator_command"].bow_plane_rad == pytest.approx(1.99)
    assert last["/infante/setpoint"].depth_profile == "pulse"
    assert last["/infante/odometry"].pose.pose.position.z == pytest.approx(-(10.0 + 1.99))


def test_bag_is_read_by_the_mcap_ros2_decoder_and_metadata_is_consistent(tmp_path):
    write_bag(tmp_path / "run2")
    messages = list(read_messages(tmp_path / "run2"))
    assert len(messages) == 200 * len(TOPICS)
    assert [m for m in messages if m.topic == "/infante/odometry"][-1].message.header.stamp.sec == 1
    info = yaml.safe_load((tmp_path / "run2" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == 1200
    assert {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]} == {
        topic: 200 for topic in TOPICS}
    assert info["duration"]["nanoseconds"] == 199 * 10_000_000
    s = summary(tmp_path / "run2")
    assert s["message_count"] == 1200 and s["duration_s"] == pytest.approx(1.99)
    # publish_time is the source stamp for stamped types
    cmd = [m for m in messages if m.topic == "/infante/actuator_command"][-1]
    assert cmd.publish_time_ns == 199 * 10_000_000


def test_series_are_in_core_conventions(tmp_path):
    write_bag(tmp_path / "run3")
    series = load_series(tmp_path / "run3")
    assert series.odometry["z"][-1] == pytest.approx(10.0 + 1.99)
    assert series.odometry["theta"][-1] == pytest.approx(0.05)
    assert series.odometry["psi"][-1] == pytest.approx(0.3)
    assert series.odometry["w"][-1] == pytest.approx(0.1)
    assert series.command["bow"][-1] == pytest.approx(1.99)
    assert series.setpoint["depth_m"][0] == 18.0


def test_an_existing_bag_is_never_overwritten(tmp_path):
    write_bag(tmp_path / "run4", n=2)
    before = (tmp_path / "run4" / "run4_0.mcap").read_bytes()
    with pytest.raises(BagError, match="already exists"):
        BagWriter(tmp_path / "run4")
    assert (tmp_path / "run4" / "run4_0.mcap").read_bytes() == before


def test_unfinished_file_is_recovered_up_to_the_last_flush(tmp_path):
    fake_clock = iter(range(10**6))
    writer = write_bag(tmp_path / "killed", n=305, close=False, flush_period_s=50,
                       wall_clock=lambda: next(fake_clock))
    # the fake wall clock ticks once a write: flushed about every 50 writes, so at most
    # about 50 messages were only in memory when the "process died"
    writer._stream.flush()  # what the OS has when the process dies (no footer, no summary)
    raw = (tmp_path / "killed" / "killed_0.mcap").read_bytes()
    (tmp_path / "partial.mcap").write_bytes(raw[: len(raw) - 17])  # and a torn last record
    result = recover(tmp_path / "partial.mcap", tmp_path / "recovered")
    total = 305 * 6
    assert total - 55 <= result["messages"] < total
    assert result["error"]  # it did stop at the torn record
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / "recovered"]) as reader:
        n = sum(1 for _ in reader.messages())
    assert n == result["messages"]


def test_write_to_unknown_topic_and_bad_compression_are_errors(tmp_path):
    with pytest.raises(BagError, match="compression"):
        BagWriter(tmp_path / "x", compression="gzip")
    w = BagWriter(tmp_path / "y")
    with pytest.raises(BagError, match="not added"):
        w.write("/nope", b"\x00\x01\x00\x00", 0)
    w.close()
    assert math.isfinite(summary(tmp_path / "y")["duration_s"])


def test_stamp_latencies_are_log_time_minus_header_stamp(tmp_path):
    """Per stamped topic from the raw bytes: a topic logged 7 ms after its stamps shows 7 ms; /clock
    (its time leads the message) 0; a message with no stamp is left out. inspect_bag.py info prints them."""
    import subprocess
    import sys

    from std_msgs.msg import String

    from infante_bag.bag_reader import stamp_latencies

    writer = BagWriter(tmp_path / "lag")
    for topic in ("/infante/depth", "/clock"):
        writer.add_topic(topic, TOPICS[topic], [qos_profile()])
    writer.add_topic("/chatter", "std_msgs/msg/String", [qos_profile()])

    for i in range(50):
        msgs = sample_messages(i)
        late = i * 10_000_000 + 7_000_000
        writer.write("/infante/depth", serialize_message(msgs["/infante/depth"]), log_time_ns=late)
        writer.write("/clock", serialize_message(msgs["/clock"]), log_time_ns=i * 10_000_000)
        writer.write("/chatter", serialize_message(String(data="hi")), log_time_ns=i * 10_000_000)
    writer.close()
    lags = stamp_latencies(tmp_path / "lag")
    assert set(lags) == {"/infante/depth", "/clock"}
    assert lags["/infante/depth"]["median_s"] == pytest.approx(0.007) and lags["/infante/depth"]["count"] == 50
    assert lags["/clock"]["max_s"] == 0.0
    script = Path(__file__).resolve().parent.parent / "scripts" / "inspect_bag.py"
    out = subprocess.run([sys.executable, str(script), "info", str(tmp_path / "lag")], capture_output=True, text=True,
                         timeout=60).stdout
    assert "7.0 / 7.0" in out and "(no stamp)" in out


def test_bad_zstd_levels_are_named(tmp_path):
    for level in (0, 23, 3.5, True):
        with pytest.raises(BagError, match=f"zstd_level.*{level!r}"):
            BagWriter(tmp_path / f"x{level}", zstd_level=level)


def test_the_column_reader_gives_what_the_message_decoder_gives_on_mixed_layouts(tmp_path):
    """Strings of changing length (frame ids, modes, sources), a foreign command on the fins' topic,
    a zero quaternion: every series of load_series equals the message-by-message decoder's, bit for bit."""
    import numpy as np

    from infante_bag.bag_reader import load_series_decoded

    topics = {"/infante/odometry": "nav_msgs/msg/Odometry",
              "/infante/actuator_state": "infante_msgs/msg/ActuatorCommand",
              "/infante/actuator_command": "infante_msgs/msg/ActuatorCommand",
              "/infante/controller_status": "infante_msgs/msg/ControllerStatus",
              "/infante/setpoint": "infante_msgs/msg/GuidanceSetpoint"}
    writer = BagWriter(tmp_path / "mixed")
    for topic, msgtype in topics.items():
        writer.add_topic(topic, msgtype)
    modes = ["tracking", "shifted_plan", "safe", ""]
    for i in range(300):
        m = sample_messages(i)
        odo = m["/infante/odometry"]
        odo.header.frame_id = "odom" if i % 7 else "a_much_longer_frame"
        if i == 150:
            odo.pose.pose.orientation.x = odo.pose.pose.orientation.y = 0.0
            odo.pose.pose.orientation.z = odo.pose.pose.orientation.w = 0.0
        status = m["/infante/mpc/status"]
        status.mode = modes[i % 4]
        status.late_steps = i // 100
        actual = ActuatorCommand(bow_plane_rad=0.001 * i, stern_plane_rad=-0.01, rudder_rad=0.02 * math.sin(i),
                                 thrust_n=140.0, source="sim_actual" if i % 50 else "intruder")
        actual.header.stamp = time_to_ros(i * 0.01)
        for topic, msg in (("/infante/odometry", odo), ("/infante/actuator_state", actual),
                           ("/infante/actuator_command", m["/infante/actuator_command"]),
                           ("/infante/controller_status", status), ("/infante/setpoint", m["/infante/setpoint"])):
            writer.write(topic, serialize_message(msg), log_time_ns=i * 10_000_000 + (1 if "state" in topic else 0))
    writer.close()
    fast, reference = load_series(tmp_path / "mixed"), load_series_decoded(tmp_path / "mixed")
    for key in ("odometry", "setpoint", "command", "actuators", "status"):
        a, b = getattr(fast, key), getattr(reference, key)
        assert list(a) == list(b), key
        for name in b:
            if b[name].dtype == object:
                assert list(a[name]) == list(b[name]), (key, name)
            else:
                np.testing.assert_array_equal(a[name], b[name], err_msg=f"{key}.{name}")
    assert fast.counts == reference.counts
    assert "intruder" in set(fast.command["source"]) and len(fast.actuators["t"]) == 294
    assert set(fast.status["mode"]) == set(modes) and np.isnan(fast.odometry["phi"][150])


def test_a_diff_compares_fields_not_the_alignment_padding(tmp_path):
    """Two bags whose payloads differ only in CDR padding (a serializer leaves it as it found it)
    are identical field for field; one changed field, one changed string length, are differences."""
    from infante_bag.bag_diff import diff_bags

    typed = sample_messages(3)["/infante/odometry"]
    data = bytearray(serialize_message(typed))
    padding = data.index(b"odom\x00") + 5  # "odom" + NUL end at 21: 22 and 23 pad the next length word
    assert padding % 4 != 0
    variants = {"same": bytes(data)}
    data[padding:padding + 3] = b"\xab\xcd\xef"[: 4 - padding % 4]
    variants["padding"] = bytes(data)
    changed = sample_messages(3)["/infante/odometry"]
    changed.pose.pose.position.x += 1e-9
    variants["field"] = serialize_message(changed)
    typed.child_frame_id = "base_link_frd"
    variants["string"] = serialize_message(typed)
    for name, payload in variants.items():
        writer = BagWriter(tmp_path / name)
        writer.add_topic("/infante/odometry", "nav_msgs/msg/Odometry")
        writer.write("/infante/odometry", variants["same"] if name == "same" else payload, 30_000_000)
        writer.close()
    (same,) = diff_bags(tmp_path / "same", tmp_path / "same")
    assert same.identical and same.bytes_identical
    (padded,) = diff_bags(tmp_path / "same", tmp_path / "padding")
    assert padded.identical and not padded.bytes_identical
    for name in ("field", "string"):
        (row,) = diff_bags(tmp_path / "same", tmp_path / name)
        assert not row.identical and row.first_difference == 0, name


def test_the_array_attitudes_are_the_scalar_ones_to_the_last_bits():
    """load_series' quaternion -> NED Euler on arrays gives what the scalar frames functions give.

    To a few units in the last place of pi, not to the bit: on a CPU with AVX-512 numpy's arcsin and
    arctan2 are SIMD versions (1-2 ulp from the C library the scalar path calls); elsewhere they are
    bit-equal. A wrong sign, axis or wrap is off by far more.
    """
    import numpy as np

    from infante_bag.bag_reader import _attitude, attitudes

    rng = np.random.default_rng(7)
    q = rng.normal(size=(20000, 4)) * rng.choice([1e-6, 1.0, 1e3], size=(20000, 1))
    q[:5] = [[0, 0, 0, 0], [np.nan, 0, 0, 1], [np.inf, 0, 0, 1], [0, 0, 0, 1e-12], [0, 0, 0.5 ** 0.5, 0.5 ** 0.5]]
    got = attitudes(*q.T)
    want = np.array([_attitude(*row) for row in q])
    assert np.array_equal(np.isnan(got), np.isnan(want))
    finite = np.isfinite(want)
    assert np.abs(got[finite] - want[finite]).max() <= 8 * np.spacing(np.pi)
    assert np.isnan(got[:4]).all() and np.isfinite(got[4:]).all()
    assert attitudes([], [], [], []).shape == (0, 3)
