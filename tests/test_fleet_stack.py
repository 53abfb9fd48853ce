"""A fleet through ROS in one process (infante_missions.fleet_stack): N namespaced stacks, one clock, one bag."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import yaml
from conftest import claim_args
from test_recorder import rosbags_counts

from infante_bag.bag_diff import diff_bags
from infante_bag.bag_reader import load_series, read_messages, summary
from infante_missions.fleet import load_fleet
from infante_missions.fleet_stack import run_fleet_stacks

REPO = Path(__file__).resolve().parent.parent


def _fleet(duration_s: float = 30.0):
    return dataclasses.replace(load_fleet("lawnmower_three"), duration_s=duration_s)


def test_three_namespaced_stacks_fly_in_lockstep_on_one_clock_into_one_bag(ros, tmp_path):
    fleet = _fleet()
    result = run_fleet_stacks(fleet, tmp_path / "bag", domain_id=ros.domain_id)
    assert result.completed and not result.lost, result.stop_reason
    assert sorted(result.health) == ["/infante_1", "/infante_2", "/infante_3"] and result.exit_code() == 0
    assert all(h.commands_applied == 300 and not h.degraded_reasons for h in result.health.values()), result.health
    counts = {t["topic"]: t["count"] for t in summary(tmp_path / "bag")["topics"]}
    for k in (1, 2, 3):
        assert counts[f"/infante_{k}/odometry"] == 3001 and counts[f"/infante_{k}/actuator_command"] == 301
    assert not [t for t in counts if t.startswith("/infante/")]  # no default vehicle
    clocks = [m.message.clock for m in read_messages(tmp_path / "bag", ["/clock"])]
    times = [c.sec + c.nanosec * 1e-9 for c in clocks]
    assert times == sorted(times) and abs(times[-1] - 30.0) < 1e-6  # one clock, never back
    static = {(t.header.frame_id, t.child_frame_id) for m in read_messages(tmp_path / "bag", ["/tf_static"])
              for t in m.message.transforms}
    assert {("map", f"infante_{k}/odom") for k in (1, 2, 3)} <= static  # one /tf tree under map
    for k, vehicle in enumerate(fleet.vehicles):
        s = load_series(tmp_path / "bag", vehicle=f"/infante_{k + 1}")
        # the physics: each vehicle started where the formation puts it and flew its own path at 2 m/s
        assert abs(s.odometry["x"][0] - vehicle.north_m) < 1e-6 and abs(s.odometry["y"][0] - vehicle.east_m) < 1e-6
        moved = np.hypot(np.diff(s.odometry["x"]), np.diff(s.odometry["y"])).sum()
        assert 48.0 < moved < 72.0, (k, moved)  # 30 s at the formation speed, 2 +/- 0.3 m/s
        assert np.all(np.abs(s.setpoint["cross_track_error_m"][100:]) < 2.0), k
        assert abs(s.odometry["z"][-1] - fleet.depth_m) < 1.0, (k, s.odometry["z"][-1])


def test_a_fleet_run_repeats_to_the_bit(ros, tmp_path):
    """Twice the same 20 s (the first messages sent, delivered after 2 s, taken, the speeds corrected): the same bag."""
    fleet = _fleet(20.0)
    for name in ("a", "b"):
        assert run_fleet_stacks(fleet, tmp_path / name, domain_id=ros.domain_id).completed
    rows = {r.topic: r for r in diff_bags(tmp_path / "a", tmp_path / "b")}
    assert rows["/infante_2/coordination/in"].count_a > 0 and rows["/infante_2/formation_speed"].count_a == 201
    # every vehicle's physics, commands and coordination to the bit
    for topic, r in rows.items():
        if topic == "/tf" or topic.endswith("/controller_status"):
            continue
        assert r.identical, topic
    for topic, r in rows.items():  # the status's input age: the clock's last digit, never more
        if topic.endswith("/controller_status"):
            assert set(r.largest_differences) <= {"input_age_s"} and max(r.largest_differences.values(),
                                                                         default=0.0) < 1e-9, (topic, r)
    # /tf: the three vehicles' transforms of one instant share a log time, in the order they came; per frame equal
    def frames(bag):
        out: dict = {}
        for m in read_messages(bag, ["/tf"]):
            for t in m.message.transforms:
                out.setdefault(t.child_frame_id, []).append(
                    (t.header.stamp.sec, t.header.stamp.nanosec, t.transform.translation.x, t.transform.translation.y,
                     t.transform.translation.z, t.transform.rotation.w))
        return out

    assert frames(tmp_path / "a") == frames(tmp_path / "b")


def test_a_vehicle_lost_mid_mission_is_reported_and_the_others_fly_on(ros, tmp_path):
    fleet = dataclasses.replace(_fleet(20.0), lose={1: 10.0})
    result = run_fleet_stacks(fleet, tmp_path / "bag", domain_id=ros.domain_id)
    assert not result.completed and list(result.lost) == ["/infante_2"], result
    assert "lost on purpose at sim time 10.00 s" in result.stop_reason
    ends = {k: load_series(tmp_path / "bag", vehicle=f"/infante_{k}").odometry["t"][-1] for k in (1, 2, 3)}
    assert abs(ends[2] - 10.0) < 1e-6 and ends[1] == ends[3] == 20.0, ends  # the fleet's time went on without it



def test_three_stacks_close_up_their_formation_over_the_lossy_channel(ros, tmp_path):
    """lawnmower_three through ROS: 30 m apart along-track (60 m end to end), 30 % loss, 2 s delay, one message
    per 4 s per vehicle: the coordination nodes' consensus closes the formation, asserted on the vehicles' own
    virtual targets (the guidance's target_s_m in the bag) and on where the vehicles are."""
    fleet = _fleet(200.0)
    result = run_fleet_stacks(fleet, tmp_path / "bag", domain_id=ros.domain_id)
    assert result.completed, result.stop_reason
    assert all(sent > 40 for sent in result.messages["sent"]) and sum(result.messages["lost"]) > 0
    gammas, ends = [], []
    for k, vehicle in enumerate(fleet.vehicles):
        s = load_series(tmp_path / "bag", vehicle=f"/infante_{k + 1}")
        gammas.append((s.setpoint["target_s_m"] - vehicle.offset_m) / vehicle.scale)
        ends.append((s.odometry["x"][-1], s.odometry["y"][-1]))
        speed = read_messages(tmp_path / "bag", [f"/infante_{k + 1}/formation_speed"])
        asked = [m.message.speed_mps for m in speed]
        assert max(asked) <= 2.3 + 1e-9 and min(asked) >= 1.7 - 1e-9  # v_d +/- the saturation
    error = np.ptp(np.array(gammas), axis=0)
    assert error[0] > 55.0 and error[-1] < 0.5 and np.all(error[-300:] < 1.0), (error[0], error[-300:].max())
    # the vehicles abreast at the end: the same distance north (their legs run north-south), 50 m apart east
    north = [n for n, _ in ends]
    east = sorted(e for _, e in ends)
    assert np.ptp(north) < 2.0 and abs(east[1] - east[0] - 50.0) < 3.0 and abs(east[2] - east[1] - 50.0) < 3.0, ends


def _run_mission(domain_id: int, *args, timeout: float = 600) -> subprocess.CompletedProcess:
    """run_mission.py on this worker's domain, handed the worker's claim on it (conftest.claim_args)."""
    extra, fds = claim_args(domain_id)
    return subprocess.run([sys.executable, str(REPO / "scripts" / "run_mission.py"), *map(str, args), *extra],
                          capture_output=True, text=True, timeout=timeout, pass_fds=fds)


def test_run_mission_flies_a_fleet_into_one_bag_foreign_readers_decode_and_a_report(domain_id, tmp_path):
    done = _run_mission(domain_id, "--fleet", "lawnmower_three", "--duration", "30", "--out", tmp_path)
    assert done.returncode == 0, done.stderr
    (run,) = list(tmp_path.iterdir())
    page = (run / "report.html").read_text(encoding="utf-8")
    for figure in ("fleet_track", "coordination_error", "gamma_speed", "fleet_depth"):
        assert f'id="{figure}"' in page and (run / "figures" / f"{figure}.png").is_file()
    assert "Messages per vehicle" in page and "/infante_3" in page
    metrics = json.loads((run / "metrics.json").read_text())
    # a 4 s frame shared out: slots at 0, 1.33 and 2.67 s, then every 4 s, before 30 s: 8, 8 and 7
    assert metrics["completed"] and metrics["messages"]["sent"] == [8, 8, 7]
    counts = rosbags_counts(run / "bag")  # a foreign reader decodes every message, the fleet's own types too
    assert counts["/infante_3/odometry"] == 3001 and counts["/infante_2/coordination/in"] > 0
    assert counts["/infante_1/formation_speed"] == 301


def test_run_mission_says_a_vehicle_lost_and_exits_failed(domain_id, tmp_path):
    from infante_missions.verdict import EXIT_FAILED

    doc = yaml.safe_load((REPO / "ros2_ws/src/infante_missions/config/fleets/lawnmower_three.yaml").read_text())
    doc.update(duration_s=20.0, lose={1: 10.0})
    (tmp_path / "lossy.yaml").write_text(yaml.safe_dump(doc))
    done = _run_mission(domain_id, "--fleet", tmp_path / "lossy.yaml", "--out", tmp_path / "out")
    assert done.returncode == EXIT_FAILED, (done.returncode, done.stderr)
    assert "/infante_2 lost: lost on purpose at sim time 10.00 s" in done.stderr and "Traceback" not in done.stderr
    (run,) = list((tmp_path / "out").iterdir())
    assert "/infante_2 lost" in (run / "report.html").read_text(encoding="utf-8")


def test_the_fleet_layout_is_the_generated_one_and_names_the_fleet_bags_fields(ros, tmp_path):
    generated = subprocess.run([sys.executable, str(REPO / "scripts" / "foxglove_layout.py"), "--fleet", "3",
                                "--stdout"], capture_output=True, text=True, check=True).stdout
    assert json.loads(generated) == json.loads((REPO / "foxglove" / "fleet.json").read_text())
    assert run_fleet_stacks(_fleet(5.0), tmp_path / "bag", domain_id=ros.domain_id).completed
    in_bag = {t["topic"] for t in summary(tmp_path / "bag")["topics"] if t["count"]}
    layout = json.loads(generated)
    plotted = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    assert len(plotted) == 12 and all(p.split(".")[0] in in_bag for p in plotted), sorted(set(plotted))
    scene = next(c for pid, c in layout["configById"].items() if pid.startswith("3D!"))
    assert scene["fixedFrame"] == "map" and all(t in in_bag for t in scene["topics"])


def test_a_paced_fleet_is_served_live_every_vehicle_on_its_topics(ros):
    from test_viewers import _free_port, _late_client

    port, got, started = _free_port(), {}, threading.Event()
    wanted = ["/infante_1/odometry", "/infante_3/odometry", "/infante_2/formation_speed"]
    client = threading.Thread(target=lambda: (started.wait(60), _late_client(port, wanted, got, 2.0)), daemon=True)
    client.start()
    result = run_fleet_stacks(_fleet(10.0), None, domain_id=ros.domain_id, rtf=2.0,
                              progress=lambda t: started.set() if t >= 2.0 else None,
                              live={"port": port, "host": "127.0.0.1"})
    client.join(30)
    assert result.completed and "error" not in got, (result.stop_reason, got.get("error"))
    assert all(got["counts"].get(t, 0) > 10 for t in wanted), got["counts"]
    assert result.wall_time_s > 4.0  # paced at 2x real time: 10 s of sim time took about 5 s


def test_a_signal_ends_a_fleet_run_with_its_bag_finished_and_the_report_of_what_ran(domain_id, tmp_path):
    import signal
    import time

    extra, fds = claim_args(domain_id)
    proc = subprocess.Popen([sys.executable, str(REPO / "scripts" / "run_mission.py"), "--fleet", "lawnmower_three",
                             "--out", str(tmp_path), *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, pass_fds=fds)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and sum(f.stat().st_size for f in tmp_path.glob("*/bag/*.mcap")) < 200_000:
            time.sleep(0.2)  # until the bag has chunks of flight in it, however slow the machine
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 130, (proc.returncode, err)
    assert "Traceback" not in err
    (run,) = list(tmp_path.iterdir())
    assert "stopped on request" in (run / "report.html").read_text(encoding="utf-8")
    counts = rosbags_counts(run / "bag")  # finished: a foreign reader takes it whole
    first, last = counts["/infante_1/odometry"], counts["/infante_3/odometry"]
    assert first > 0 and abs(first - last) <= 10, (first, last)  # stopped together: one command period apart at most


def test_a_fleet_with_one_vehicle_degraded_exits_degraded_and_one_lost_exits_failed():
    from infante_missions.fleet_stack import FleetResult
    from infante_missions.verdict import EXIT_DEGRADED, EXIT_FAILED, RunHealth

    def result(completed=True, lost=None, **health):
        return FleetResult(10.0, 1.0, completed, "", lost or {}, {}, {}, health={
            "/infante_1": RunHealth(), "/infante_2": RunHealth(**health)})

    assert result().exit_code() == 0
    assert result(safe_command_episodes=1).exit_code() == EXIT_DEGRADED  # a vehicle flown on its safe command
    assert result(False, {"/infante_2": "lost"}).exit_code() == EXIT_FAILED
    assert result(safe_command_episodes=1).exit_code(interrupted=True) == 130
