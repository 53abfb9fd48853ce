"""A stack in a vehicle's namespace (the fleet's building block): its topics /infante_1/..., its frames
infante_1/odom and infante_1/base_link under a shared map, /clock and /tf shared; started the ROS way."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from infante_bag.bag_reader import load_series, read_messages, summary
from infante_missions.scenario import load_scenario
from infante_missions.stack import run_in_process
from infante_ros.topics import resolve, vehicle_frame, vehicle_of

REPO = Path(__file__).resolve().parent.parent


def test_names_and_frames_of_a_vehicle():
    assert vehicle_of("/") == vehicle_of("/infante") == ""
    assert resolve("/infante/odometry", "/infante_3") == "/infante_3/odometry"
    assert resolve("/clock", "/infante_3") == "/clock" and resolve("/tf", "/infante_3") == "/tf"
    assert vehicle_frame("base_link", "/infante_3") == "infante_3/base_link" and vehicle_frame("map", "/x") == "map"
    assert vehicle_frame("infante_3/odom", "/infante_3") == "infante_3/odom"  # never twice
    with pytest.raises(ValueError, match="not a vehicle namespace"):
        vehicle_of("/3bad")


@pytest.mark.parametrize("name, controller", [("circle_depth", "gs"), ("nav_circle_depth", "mpc")])
def test_a_namespaced_stack_flies_on_its_own_topics_and_frames(ros, tmp_path, name, controller):
    scenario = dataclasses.replace(load_scenario(name), duration_s=20.0)
    result = run_in_process(scenario, controller, tmp_path / "bag", domain_id=ros.domain_id, namespace="/infante_1")
    assert result.completed, result.stop_reason
    counts = {t["topic"]: t["count"] for t in summary(tmp_path / "bag")["topics"]}
    shared = {"/clock", "/tf", "/tf_static"}
    assert all(t.startswith("/infante_1/") for t in set(counts) - shared), sorted(counts)
    assert counts["/infante_1/odometry"] == counts["/clock"] == 2001 and counts["/infante_1/actuator_command"] == 201
    odometry = [m.message for m in read_messages(tmp_path / "bag", ["/infante_1/odometry"])]
    assert {(m.header.frame_id, m.child_frame_id) for m in odometry} == {("infante_1/odom", "infante_1/base_link")}
    (static,) = [m.message for m in read_messages(tmp_path / "bag", ["/tf_static"])]
    pairs = {(t.header.frame_id, t.child_frame_id) for t in static.transforms}
    assert ("map", "infante_1/odom") in pairs and ("infante_1/base_link", "infante_1/base_link_frd") in pairs
    tf_pairs = {(t.header.frame_id, t.child_frame_id) for m in read_messages(tmp_path / "bag", ["/tf"])
                for t in m.message.transforms}
    assert tf_pairs == {("infante_1/odom", "infante_1/base_link")}
    # the physics: it flew its circle at its speed (ENU: x east, y north), holding its depth
    east = np.array([m.pose.pose.position.x for m in odometry])
    north = np.array([m.pose.pose.position.y for m in odometry])
    travelled = np.sum(np.hypot(np.diff(east), np.diff(north)))
    assert 35.0 < travelled < 45.0, travelled  # 2 m/s for 20 s
    depth = -np.array([m.pose.pose.position.z for m in odometry])
    assert abs(depth[-1] - 10.0) < 0.5, depth[-1]
    commands = [m.message for m in read_messages(tmp_path / "bag", ["/infante_1/actuator_command"])]
    assert any(abs(c.rudder_rad) > 0.01 for c in commands)  # steered on its own path
    # the report's reader takes one vehicle of a bag
    series = load_series(tmp_path / "bag", vehicle="/infante_1")
    assert len(series.odometry["t"]) == 2001 and len(series.setpoint["t"]) == 201 and len(series.command["t"]) == 201
    assert series.path_xy_ned is not None and len(series.path_xy_ned) > 10
    assert np.allclose(series.odometry["z"], depth) and not len(load_series(tmp_path / "bag").odometry["t"])


def _start(*args, domain: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(REPO / "scripts" / "start_node.py"), "--domain-id", str(domain),
                             *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_start_node_takes_a_namespace_the_ros_way_and_refuses_a_second_one_there(domain_id):
    sim = _start("sim", "--param", "mode:=paced", "--param", "duration_s:=600.0", "--ros-args", "-r",
                 "__ns:=/infante_1", domain=domain_id)
    try:
        look = None
        for _ in range(10):  # discovery on a loaded machine
            look = subprocess.run([sys.executable, str(REPO / "scripts" / "introspect.py"), "--domain-id",
                                   str(domain_id), "topics"], capture_output=True, text=True, timeout=60)
            if "/infante_1/odometry" in look.stdout:
                break
            time.sleep(1.0)
        assert "/infante_1/odometry" in look.stdout and "/infante/odometry" not in look.stdout, look.stdout
        again = _start("sim", "--namespace", "/infante_1", domain=domain_id)
        out, err = again.communicate(timeout=60)
        assert again.returncode == 2 and "'/infante_1/infante_sim' already runs" in err, err
    finally:
        sim.terminate()
        sim.communicate(timeout=30)


def test_a_namespace_that_is_not_a_vehicles_is_one_line_and_exit_2(domain_id):
    bad = _start("sim", "--namespace", "/3bad", domain=domain_id)
    out, err = bad.communicate(timeout=60)
    assert bad.returncode == 2 and err.count("\n") == 1 and "not a vehicle namespace" in err, err
