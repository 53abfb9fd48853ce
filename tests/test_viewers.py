"""What a viewer gets: the vehicle's marker, the LOS aim point and the MPC's predicted path in the bags
(with Jazzy's type hashes), the QoS the publishers offer, the Foxglove layout, and the live view over
the Foxglove WebSocket protocol decoded by a plain WebSocket client."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import struct
import subprocess
import sys
import threading
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
LAYOUT = REPO / "foxglove" / "infante.json"


@pytest.fixture(scope="module")
def circle_bag(tmp_path_factory):
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process
    from infante_ros.discovery import pick_domain

    bag = tmp_path_factory.mktemp("viewers") / "bag"
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=12.0)
    result = run_in_process(scenario, "mpc", bag, domain_id=pick_domain())
    assert result.completed
    return bag


def test_the_bag_carries_the_vehicle_the_aim_point_and_the_prediction(circle_bag):
    from rosbags.typesys import Stores, get_typestore

    from infante_bag.bag_reader import read_messages

    seen: dict[str, list] = {}
    for item in read_messages(circle_bag):
        if item.topic in ("/infante/vehicle_marker", "/infante/los_target", "/infante/mpc_prediction",
                          "/infante/odometry"):
            seen.setdefault(item.topic, []).append(item.message)
    hull = seen["/infante/vehicle_marker"][0]
    assert hull.type == 11 and hull.header.frame_id == "base_link" and hull.frame_locked  # TRIANGLE_LIST
    assert len(hull.points) % 3 == 0 and len(hull.points) > 300
    xs = [p.x for p in hull.points]
    assert max(xs) == pytest.approx(2.0) and min(xs) < -2.4  # bow ahead of the centre of gravity, x forward
    target = seen["/infante/los_target"][-1]
    odometry = seen["/infante/odometry"][-1]
    assert target.header.frame_id == "odom" and target.type == 2  # a sphere in odom (ENU)
    ahead = ((target.pose.position.x - odometry.pose.pose.position.x) ** 2
             + (target.pose.position.y - odometry.pose.pose.position.y) ** 2) ** 0.5
    assert 15.0 < ahead < 25.0  # the lookahead (20 m) ahead of the vehicle
    prediction = seen["/infante/mpc_prediction"][-1]
    assert prediction.header.frame_id == "odom" and len(prediction.poses) == 20  # the depth loop's horizon
    first = prediction.poses[0].pose.position
    assert abs(first.x - odometry.pose.pose.position.x) < 1.0 and abs(first.y - odometry.pose.pose.position.y) < 1.0
    assert 9.0 < -first.z < 12.0  # ENU: z up, the vehicle 10 m down
    stamps = [p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 for p in prediction.poses]
    now = prediction.header.stamp.sec + prediction.header.stamp.nanosec * 1e-9
    assert stamps == pytest.approx([now + 0.1 * (k + 1) for k in range(20)], abs=1e-6)  # along the horizon
    metadata = yaml.safe_load((circle_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    hashes = {t["topic_metadata"]["type"]: t["topic_metadata"]["type_description_hash"]
              for t in metadata["topics_with_message_count"]}
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for msgtype in ("visualization_msgs/msg/Marker", "nav_msgs/msg/Path", "tf2_msgs/msg/TFMessage"):
        assert hashes[msgtype] == jazzy.hash_rihs01(msgtype), msgtype


def test_the_recorded_qos_is_what_the_publishers_offer(ros, tmp_path):
    """A setpoint publisher offering a 5 s lifespan: the bag says so (not the stack's table); a
    topic never published is still listed, with the stack's own QoS."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile

    from infante_bag.recorder_node import RecorderNode
    from infante_msgs.msg import GuidanceSetpoint

    recorder = ros.add(RecorderNode(bag=str(tmp_path / "bag"), topics=["/infante/path", "/infante/setpoint"],
                                    context=ros.context))
    node = ros.add(rclpy.create_node("foreign_setpoint", context=ros.context))
    publisher = node.create_publisher(GuidanceSetpoint, "/infante/setpoint",
                                      QoSProfile(depth=3, lifespan=Duration(seconds=5)))
    assert ros.spin_until(lambda: publisher.get_subscription_count() > 0, 10)
    publisher.publish(GuidanceSetpoint())
    assert ros.spin_until(lambda: recorder.received["/infante/setpoint"] >= 1, 10)
    recorder.close()
    metadata = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
               for t in metadata["topics_with_message_count"]}
    setpoint = offered["/infante/setpoint"]
    # DDS discovery carries reliability, durability, deadline, lifespan and liveliness, not the history
    # (rosbag2's own bags say history unknown, depth 0 for the same reason)
    assert len(setpoint) == 1 and setpoint[0]["lifespan"] == {"sec": 5, "nsec": 0}, setpoint
    assert setpoint[0]["reliability"] == "reliable" and setpoint[0]["history"] == "unknown"
    assert offered["/infante/path"][0]["durability"] == "transient_local"  # never published: the stack's own


# ----------------------------------------------------------------------------- Foxglove
def test_the_layout_file_is_the_generated_one_in_the_apps_form_and_names_real_fields(circle_bag):
    """foxglove/infante.json is what scripts/foxglove_layout.py writes, in the form the Foxglove app
    exports and imports (configById + a first/second layout tree); every panel of the tree is
    configured once; every plotted path is a field of a topic the bag has; one unit per plot."""
    from infante_bag.bag_reader import summary
    from infante_bag.bag_writer import MessageDefinitions
    from infante_ros.topics import BY_NAME, NAVIGATION_TOPICS

    generated = subprocess.run([sys.executable, str(REPO / "scripts" / "foxglove_layout.py"), "--stdout"],
                               capture_output=True, text=True, check=True).stdout
    assert json.loads(generated) == json.loads(LAYOUT.read_text())
    layout = json.loads(generated)
    assert set(layout) == {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"}
    panels = layout["configById"]
    leaves = []

    def walk(tree):
        if isinstance(tree, str):
            leaves.append(tree)
            return
        assert set(tree) == {"first", "second", "direction", "splitPercentage"}, tree
        assert tree["direction"] in ("row", "column") and 0 < tree["splitPercentage"] < 100
        walk(tree["first"])
        walk(tree["second"])

    walk(layout["layout"])
    assert sorted(leaves) == sorted(panels)  # each configured panel is placed once
    assert {pid.split("!")[0] for pid in panels} == {"3D", "Plot"}
    definitions = MessageDefinitions()
    in_bag = {t["topic"] for t in summary(circle_bag)["topics"] if t["count"]}
    plotted = [p["value"] for pid, config in panels.items() for p in config.get("paths", [])]
    assert len(plotted) >= 11
    for path in plotted:
        topic, _, fields = path.partition(".")
        # the circle's bag flies on the truth: the estimate's own topics are in a navigation bag only
        assert topic in BY_NAME and (topic in in_bag or topic in NAVIGATION_TOPICS), path
        first = fields.split(".")[0]
        assert f" {first}" in definitions.schema(BY_NAME[topic].msgtype).split("\n================")[0], path
    for pid, config in panels.items():
        if pid.startswith("Plot!"):
            units = {config.get("yAxisLabel")}
            assert len(units) == 1 and None not in units, (pid, config.get("foxglovePanelTitle"))
    heading = next(c for c in panels.values() if c.get("foxglovePanelTitle", "").startswith("heading"))
    assert any(p["value"].startswith("/infante/odometry.") for p in heading["paths"])  # the measured heading
    three_d = next(config for pid, config in panels.items() if pid.startswith("3D!"))
    for topic in ("/infante/path", "/infante/vehicle_marker", "/infante/los_target", "/infante/mpc_prediction"):
        assert three_d["topics"][topic]["visible"], topic
    assert three_d["followTf"] == "base_link"


def _foxql(values, modifiers: str):
    """The FoxQL scalar modifiers the layout uses (@negative, @add, @mul, @div, @tan, @atan) applied to ``values``."""
    import math
    import re

    import numpy as np

    out = np.asarray(values, dtype=float)
    for name, arg in re.findall(r"@(\w+)(?:\(([^)]*)\))?", modifiers):
        number = float(arg) if arg else math.nan
        out = {"negative": -out, "tan": np.tan(out), "atan": np.arctan(out),
               "add": out + number, "mul": out * number, "div": out / number}[name]
    return out


def test_the_heading_panel_draws_the_measured_heading_and_its_setpoint_wrapped_alike():
    """The measured heading (pi/2 - the ENU yaw, in [-pi/2, 3pi/2]) and its setpoint (in [-pi, pi]) were drawn
    2 pi apart for a quarter of each lap: the layout's expressions, evaluated over a whole lap, must agree."""
    import math

    import numpy as np

    layout = json.loads(LAYOUT.read_text())
    heading = next(c for c in layout["configById"].values() if c.get("foxglovePanelTitle", "").startswith("heading"))
    paths = {p["label"]: p["value"] for p in heading["paths"]}
    compass = np.linspace(-math.pi, math.pi, 3601)[1:]  # a lap of NED headings, (-pi, pi]
    enu_yaw = np.angle(np.exp(1j * (math.pi / 2 - compass)))  # what the quaternion's @rpy.yaw gives, (-pi, pi]
    for label in ("heading (measured)", "heading (truth, on the estimate)"):
        measured = _foxql(enu_yaw, paths[label].split(".@rpy.yaw", 1)[1])
        setpoint = _foxql(np.angle(np.exp(1j * (compass + 0.01))), paths["setpoint"].split(".heading_rad", 1)[1])
        for values in (measured, setpoint):
            assert np.all(values >= -math.pi - 1e-9) and np.all(values <= math.pi + 1e-9)
        drawn = np.abs(measured - setpoint)
        assert np.mean(drawn < 0.02) > 0.99, (label, np.mean(drawn < 0.02))  # apart only across the wrap itself


def _ws_client(port: int, topic: str, out: dict, also: tuple[str, ...] = ()) -> None:
    """Connect with the Foxglove SDK's subprotocol, read the advertisements, subscribe to ``topic``, keep
    the first binary message data frame; read on until the channels ``also`` are advertised too (each is
    advertised when its topic appears, in whatever order a loaded machine gives)."""
    import websockets

    async def connect():
        for _ in range(150):  # the server starts with the stack: retry until it listens
            try:
                return await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                                open_timeout=20)
            except OSError:
                await asyncio.sleep(0.2)
        raise TimeoutError(f"nothing listens on 127.0.0.1:{port}")

    async def run():
        async with await connect() as ws:
            channels = {}
            while topic not in channels:
                frame = await asyncio.wait_for(ws.recv(), 20)
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get("op") == "advertise":
                        channels.update({c["topic"]: c for c in msg["channels"]})
            out["channels"] = channels
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 42,
                                                                          "channelId": channels[topic]["id"]}]}))
            while "payload" not in out or not set(also) <= set(channels):
                frame = await asyncio.wait_for(ws.recv(), 20)
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get("op") == "advertise":
                        channels.update({c["topic"]: c for c in msg["channels"]})
                elif frame[0] == 0x01 and "payload" not in out:  # message data
                    out["subscription"], out["log_time"] = struct.unpack_from("<IQ", frame, 1)
                    out["payload"] = frame[13:]

    try:
        asyncio.run(run())
    except Exception as exc:  # reported by the test
        out["error"] = f"{type(exc).__name__}: {exc}"


def test_the_live_view_serves_the_stack_to_a_websocket_client(tmp_path):
    """run_in_process with a live view on a free port: a client receives the channel advertisements
    (ros2msg schemas, cdr) and an odometry message that decodes to the vehicle's pose. The run lasts
    until the client has what it waits for (the stack's ``should_stop``), not a fixed 4 s of wall time:
    on a loaded machine an 8 s paced run ended before the client had subscribed."""
    import socket

    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process
    from infante_ros.discovery import pick_domain

    with socket.socket() as s:  # a free port (the node binds it again right after)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    got: dict = {}
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=200.0)
    client = threading.Thread(target=_ws_client, args=(port, "/infante/odometry", got,
                                                       ("/tf", "/infante/vehicle_marker", "/infante/setpoint")),
                              daemon=True)
    client.start()
    result = run_in_process(dataclasses.replace(scenario), "gs", None, domain_id=pick_domain(),
                            sim_overrides={"mode": "paced", "real_time_factor": 2.0},
                            live={"port": port, "host": "127.0.0.1"}, should_stop=lambda: not client.is_alive())
    client.join(30)
    assert "error" not in got, got.get("error")
    assert result.stop_reason.startswith("stopped on request"), result.stop_reason  # the client's end
    assert not (result.diverged or result.lost), result
    odometry = got["channels"]["/infante/odometry"]
    assert odometry["encoding"] == "cdr" and odometry["schemaEncoding"] == "ros2msg"
    assert odometry["schemaName"] == "nav_msgs/msg/Odometry"
    assert "geometry_msgs/PoseWithCovariance" in odometry["schema"]
    assert {"/tf", "/infante/vehicle_marker", "/infante/setpoint"} <= set(got["channels"])
    decode = DecoderFactory().decoder_for("cdr", Schema(id=1, name=odometry["schemaName"], encoding="ros2msg",
                                                        data=odometry["schema"].encode()))
    msg = decode(got["payload"])
    assert got["subscription"] == 42 and msg.header.frame_id == "odom" and msg.child_frame_id == "base_link"
    assert -11.0 < msg.pose.pose.position.z < -9.0  # 10 m down, ENU
    assert got["log_time"] == msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _late_client(port: int, topics: list[str], out: dict, seconds: float, got_all: threading.Event | None = None,
                 until: threading.Event | None = None) -> None:
    """Connect (the stack already runs), subscribe to ``topics``, count their messages and the time
    broadcasts for ``seconds`` of wall time; set ``got_all`` once each topic has a message, and read
    on until ``until`` is set (then 0.5 s more), when given."""
    import time

    import websockets

    async def run():
        async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                      open_timeout=20) as ws:
            channels, ids, counts, times = {}, {}, {}, []
            end, waiting = time.monotonic() + seconds, until
            while time.monotonic() < end or (waiting is not None and not waiting.is_set()):
                if waiting is not None and waiting.is_set():
                    end = max(end, time.monotonic() + 0.5)
                    waiting = None
                try:
                    frame = await asyncio.wait_for(ws.recv(), max(0.05, end - time.monotonic()))
                except TimeoutError:
                    break
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg.get("op") == "serverInfo":
                        out["capabilities"] = msg.get("capabilities", [])
                    elif msg.get("op") == "advertise":
                        channels.update({c["topic"]: c for c in msg["channels"]})
                        new = [t for t in topics if t in channels and t not in ids.values()]
                        subs = [{"id": len(ids) + k, "channelId": channels[t]["id"]} for k, t in enumerate(new)]
                        ids.update({sub["id"]: t for sub, t in zip(subs, new)})
                        if subs:
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif frame[0] == 0x01:  # message data
                    topic = ids[struct.unpack_from("<I", frame, 1)[0]]
                    counts[topic] = counts.get(topic, 0) + 1
                    if got_all is not None and all(counts.get(t, 0) for t in topics):
                        got_all.set()
                elif frame[0] == 0x02:  # time
                    times.append(struct.unpack_from("<Q", frame, 1)[0])
            out["counts"], out["times"] = counts, times

    try:
        asyncio.run(run())
    except Exception as exc:  # reported by the test
        out["error"] = f"{type(exc).__name__}: {exc}"


LATCHED = ["/tf_static", "/infante/path", "/infante/vehicle_marker"]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_late_client_gets_the_latched_topics_and_the_sim_time():
    """A client that connects 3 s of sim time after start-up still receives /tf_static, the path and
    the hull (published once, transient local), and the server's time is the sim time."""
    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process
    from infante_ros.discovery import pick_domain

    port, got, started = _free_port(), {}, threading.Event()
    first_has_all, second, second_done = threading.Event(), {}, threading.Event()
    client = threading.Thread(target=lambda: (started.wait(60), _late_client(port, LATCHED, got, 3.0, first_has_all,
                                                                               second_done)), daemon=True)
    # a second client subscribes while the first is connected: the latched messages go to it, not again to the first
    other = threading.Thread(target=lambda: (first_has_all.wait(60), _late_client(port, LATCHED, second, 1.5),
                                             second_done.set()), daemon=True)
    client.start()
    other.start()
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=12.0)
    result = run_in_process(scenario, "gs", None, domain_id=pick_domain(),
                            progress=lambda t: started.set() if t >= 3.0 else None,
                            sim_overrides={"mode": "paced", "real_time_factor": 2.0},
                            live={"port": port, "host": "127.0.0.1"})
    client.join(30)
    other.join(30)
    assert result.completed and "error" not in got and "error" not in second, (got.get("error"), second.get("error"))
    assert "time" in got["capabilities"]
    assert all(got["counts"].get(topic, 0) == 1 for topic in LATCHED), got["counts"]  # once: not the other's copy
    assert all(second["counts"].get(topic, 0) == 1 for topic in LATCHED), second["counts"]
    times = got["times"]
    assert len(times) >= 10 and times == sorted(times) and 3e9 <= times[0] < times[-1] <= 12.01e9  # sim time [ns]


def test_foxglove_npm_client_sees_every_topic():
    """Foxglove's own npm client (@foxglove/ws-protocol 0.8.0, given the foxglove.sdk.v1 subprotocol),
    connected after start-up: it is served every stack topic, the latched ones included, and the time."""
    import shutil

    from infante_missions.scenario import load_scenario, run_topics
    from infante_missions.stack import run_in_process
    from infante_ros.discovery import pick_domain

    check = REPO / "foxglove" / "client-check"
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("node and npm are not installed (scripts: foxglove/client-check/check.cjs)")
    if not (check / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
        npm = subprocess.run(["npm", "ci", "--no-audit", "--no-fund", "--ignore-scripts"], cwd=check,
                             capture_output=True, text=True, timeout=300)
        if npm.returncode != 0:  # no registry reachable: say so rather than fail on the network
            pytest.skip(f"npm ci of foxglove/client-check failed: {npm.stderr.strip().splitlines()[-1:]}")
    port, procs = _free_port(), []

    def start_client(t: float) -> None:
        if t >= 3.0 and not procs:
            procs.append(subprocess.Popen(["node", str(check / "check.cjs"), f"ws://127.0.0.1:{port}", "3000"],
                                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))

    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=12.0)
    result = run_in_process(scenario, "mpc", None, domain_id=pick_domain(), progress=start_client,
                            sim_overrides={"mode": "paced", "real_time_factor": 2.0},
                            live={"port": port, "host": "127.0.0.1"})
    out, err = procs[0].communicate(timeout=60)
    assert result.completed and procs[0].returncode == 0, err
    seen = json.loads(out.strip().splitlines()[-1])
    assert seen["subprotocol"] == "foxglove.sdk.v1" and "time" in seen["serverInfo"]["capabilities"]
    # the run's own topics: a run on the truth advertises no sensor and no truth topic (they stayed empty)
    assert set(seen["channels"]) == set(run_topics(scenario, "mpc")) and "/infante/imu" not in seen["channels"]
    assert all(c["encoding"] == "cdr" and c["schemaEncoding"] == "ros2msg" for c in seen["channels"].values())
    missing = sorted(name for name in seen["channels"] if seen["received"].get(name, 0) == 0)
    assert not missing, (missing, seen["received"])  # every advertised topic is served
    assert seen["times"] >= 10


def test_the_live_view_refuses_a_taken_port_in_one_line(ros):
    import socket

    from rclpy.parameter import Parameter

    from infante_bag.live_view import LiveViewNode

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(ValueError, match=f"cannot listen on 127.0.0.1:{port}"):
            LiveViewNode(context=ros.context, parameter_overrides=[Parameter("port", value=port)])
