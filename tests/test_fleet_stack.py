"""A fleet through ROS in one process (infante_missions.fleet_stack): N namespaced stacks, one clock, one bag."""

from __future__ import annotations

import dataclasses

import numpy as np

from infante_bag.bag_diff import diff_bags
from infante_bag.bag_reader import load_series, read_messages, summary
from infante_missions.fleet import load_fleet
from infante_missions.fleet_stack import run_fleet_stacks


def _fleet(duration_s: float = 30.0):
    return dataclasses.replace(load_fleet("lawnmower_three"), duration_s=duration_s)


def test_three_namespaced_stacks_fly_in_lockstep_on_one_clock_into_one_bag(ros, tmp_path):
    fleet = _fleet()
    result = run_fleet_stacks(fleet, tmp_path / "bag", domain_id=ros.domain_id)
    assert result.completed and not result.lost, result.stop_reason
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
