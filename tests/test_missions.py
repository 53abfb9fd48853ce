"""End-to-end missions: every scenario (short) through the ROS stack in one process, one run
with a process per node, determinism, and the mission runner's safety of names."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import claim_args

from infante_bag.bag_reader import load_series, read_messages
from infante_missions.metrics import fit_circle
from infante_missions.scenario import ScenarioError, list_scenarios, load_scenario, scenario_from_document
from infante_missions.stack import run_in_process
from infante_sim.params import load_parameters

REPO = Path(__file__).resolve().parent.parent
LIMIT = load_parameters().fin_limit


def short(name: str, duration: float):
    return dataclasses.replace(load_scenario(name), duration_s=duration)


def fins_within_limits(series) -> bool:
    return all(np.max(np.abs(series.command[f])) <= LIMIT + 1e-9 for f in ("bow", "stern", "rudder"))


def test_all_six_scenarios_exist_and_validate():
    assert set(list_scenarios()) >= {"seed_turning_circle", "seed_mpc_pulse", "seed_gs_dive_200m", "circle_depth",
                                     "speed_schedule", "current"}


@pytest.mark.parametrize("doc, field", [
    ({"name": "x", "duration_s": -1}, "duration_s"),
    ({"name": "../evil", "duration_s": 10}, "name"),
    ({"name": "x", "duration_s": 10, "initial": {"depth_m": -5}}, "initial.depth_m"),
    ({"name": "x", "duration_s": 10, "guidance": {"circle_radius_m": 5.0}}, "circle_radius_m"),
    ({"name": "x", "duration_s": 10, "guidance": {"wobble": 1}}, "guidance.wobble"),
    ({"name": "x", "duration_s": 10, "controllers": ["pid"]}, "controllers"),
    ({"name": "x", "duration_s": 10, "current": {"east_mps": "fast"}}, "current.east_mps"),
])
def test_bad_scenarios_are_refused_naming_the_field(doc, field):
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        scenario_from_document(doc)


def test_turning_circle_open_loop(ros, tmp_path):
    run_in_process(short("seed_turning_circle", 120.0), "open_loop", tmp_path / "b", domain_id=ros.domain_id)
    o = load_series(tmp_path / "b").odometry
    late = o["t"] > 60
    _, _, radius = fit_circle(o["x"][late], o["y"][late])
    assert 2 * radius == pytest.approx(85.4, abs=1.0)  # the steady circle at 0.2 rad rudder (see test_model)
    assert np.max(np.abs(o["z"] - 30.0)) < 1.0


@pytest.fixture(scope="module")
def long_gs_run(domain_id, tmp_path_factory):
    """The whole 600 s circle_depth mission with the GS controller through ROS, flown once per module:
    (its StackResult, its bag). Its first 150 s are the short mission's (the same scenario, deterministic)."""
    bag = tmp_path_factory.mktemp("long") / "long"
    return run_in_process(load_scenario("circle_depth"), "gs", bag, domain_id=domain_id), bag


@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_circle_depth_follows_the_circle_and_the_depth(ros, tmp_path, controller, request):
    if controller == "gs":  # the 600 s run the module flies anyway
        bag = request.getfixturevalue("long_gs_run")[1]
    else:
        bag = tmp_path / "b"
        run_in_process(short("circle_depth", 150.0), controller, bag, domain_id=ros.domain_id)
    s = load_series(bag)
    o, sp = s.odometry, s.setpoint
    assert fins_within_limits(s)
    # depth step to 20 m at t = 60 s (the next, to 15 m, at 300 s); circle joined long before
    settled = (sp["t"] > 110) & (sp["t"] <= 150)
    assert np.max(np.abs(sp["cross_track_error_m"][settled])) < 3.0
    late = (o["t"] > 110) & (o["t"] <= 150)
    assert late.sum() > 3000 and np.max(np.abs(o["z"][late] - 20.0)) < 0.3
    assert s.path_xy_ned is not None and len(s.path_xy_ned) > 100


@pytest.mark.parametrize("controller", ["mpc", "gs"])
def test_speed_schedule_and_current_stay_stable(controller):
    """On the pure core, the loop the campaigns fly (the ROS stack flies the pure core's figures:
    test_nav_stack's parity run; the controllers schedule on the speed log through ROS: test_stamps)."""
    from types import SimpleNamespace

    from infante_missions.campaign import run_scenario_core

    s = SimpleNamespace(**run_scenario_core(short("speed_schedule", 110.0), controller))
    late = s.odometry["t"] > 100  # 8 m step at t = 40 s while the speed ramps
    assert np.max(np.abs(s.odometry["z"][late] - 18.0)) < 0.2
    assert fins_within_limits(s)
    s = SimpleNamespace(**run_scenario_core(short("current", 150.0), controller))
    late = s.odometry["t"] > 130  # the depth step to 20 m is at t = 60 s
    assert np.max(np.abs(s.odometry["z"][late] - 20.0)) < 0.1  # offset-free under a 0.3 m/s current
    assert np.max(np.abs(s.setpoint["cross_track_error_m"][s.setpoint["t"] > 100])) < 6.0


def test_gs_dive_through_ros(ros, tmp_path):
    run_in_process(short("seed_gs_dive_200m", 60.0), "gs", tmp_path / "d", domain_id=ros.domain_id)
    o = load_series(tmp_path / "d").odometry
    # the reference model descends at u sin(0.25) ~ 0.49 m/s: 50 s of dive ~ 24 m
    assert 15.0 < o["z"][-1] - 10.0 < 30.0
    assert np.max(np.abs(o["theta"])) < 0.35


def test_same_scenario_twice_gives_identical_payloads(ros, tmp_path):
    scenario = short("circle_depth", 30.0)
    for name in ("one", "two"):
        run_in_process(scenario, "mpc", tmp_path / name, domain_id=ros.domain_id)

    def payloads(bag):
        out = {}
        for m in read_messages(bag):
            if m.topic in ("/infante/odometry", "/infante/actuator_command", "/infante/setpoint"):
                out.setdefault(m.topic, []).append(repr(m.message))
        return out

    a, b = payloads(tmp_path / "one"), payloads(tmp_path / "two")
    assert a.keys() == b.keys() and all(len(a[k]) > 100 for k in a)
    assert a == b


@pytest.mark.slow  # > 10 s; still part of make test
def test_mission_runner_with_a_process_per_node(ros, tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id))
    claim, fds = claim_args(ros.domain_id)
    result = subprocess.run([sys.executable, str(REPO / "scripts" / "run_mission.py"), "--scenario", "seed_mpc_pulse",
                             "--controller", "gs", "--processes", "--duration", "40", "--out", str(tmp_path), *claim],
                            env=env, capture_output=True, text=True, timeout=300, pass_fds=fds)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    run_dir = next(tmp_path.iterdir())
    assert (run_dir / "report.html").is_file() and (run_dir / "metrics.json").is_file()
    s = load_series(run_dir / "bag_gs")
    assert s.counts["/infante/odometry"] == 4001  # lossless across processes too
    late = s.odometry["t"] > 38
    assert np.max(np.abs(s.odometry["z"][late] - 18.0)) < 0.5
    assert "settling time" in result.stdout and "report:" in result.stdout


def test_output_names_never_escape_the_output_directory(tmp_path):
    sys.path.insert(0, str(REPO / "scripts"))
    from _common import safe_child

    assert safe_child(tmp_path, "circle_depth_1").parent == tmp_path.resolve()
    for bad in ("../x", "a/b", "..", "/etc/passwd", ""):
        with pytest.raises(ValueError):
            safe_child(tmp_path, bad)


@pytest.mark.slow  # > 10 s; still part of make test
def test_a_600_s_mission_at_100_hz_loses_no_message(long_gs_run):
    result, bag = long_gs_run
    assert result.steps == 60000 and result.missed_commands == 0
    for topic in ("/infante/odometry", "/infante/depth", "/infante/actuator_state", "/clock"):
        assert result.recorded[topic] == 60001, topic
    for topic in ("/infante/actuator_command", "/infante/setpoint", "/infante/controller_status"):
        assert result.recorded[topic] == 6001, topic
    from infante_bag.bag_reader import summary

    counts = {t["topic"]: t["count"] for t in summary(bag)["topics"]}
    assert counts == {k: v for k, v in result.recorded.items()}


def test_a_run_cut_short_by_its_wall_deadline_says_so(ros, tmp_path):
    """A 600 s mission given 2 s of wall time stops early: the result, the report and metrics.json say so."""
    import json

    from infante_missions.report import write_report

    scenario = load_scenario("circle_depth")
    result = run_in_process(scenario, "gs", tmp_path / "b", domain_id=ros.domain_id, timeout_s=2.0)
    assert not result.completed
    assert "wall deadline of 2 s" in result.stop_reason and result.sim_time_s < scenario.duration_s
    run = {"bag": tmp_path / "b", "real_time_factor": result.real_time_factor, "completed": result.completed,
           "stop_reason": result.stop_reason}
    out = write_report(scenario, {"gs": run}, tmp_path, load_parameters().fin_limit)
    assert "gs: cut short" in out["report"].read_text(encoding="utf-8")
    def no_bare_nan(name):
        raise AssertionError(f"metrics.json holds a bare {name}: not JSON")

    metrics = json.loads((tmp_path / "metrics.json").read_text(encoding="utf-8"), parse_constant=no_bare_nan)
    assert metrics["gs"]["completed"] is False and "wall deadline" in metrics["gs"]["stop_reason"]


def test_a_lockstep_run_has_no_wall_deadline_but_a_stall_stops_it(ros, tmp_path):
    """The simulator awaits a command for t = 0.05 s that no controller sends (its period is 0.1 s) and
    holds for an hour: no progress of sim time for 3 s of wall time ends the run as stalled."""
    import time

    scenario = load_scenario("seed_mpc_pulse")
    start = time.monotonic()
    result = run_in_process(scenario, "gs", tmp_path / "b", domain_id=ros.domain_id, stall_s=3.0,
                            sim_overrides={"command_period_s": 0.05, "lockstep_hold_s": 3600.0})
    assert not result.completed and result.stop_reason.startswith("stalled: sim time stayed at 0.05 s")
    assert time.monotonic() - start < 60.0  # the stall, not the 110 s scenario, ended it


@pytest.mark.slow  # > 10 s; still part of make test
def test_a_run_of_processes_has_no_wall_deadline_but_a_stall_stops_it(tmp_path, domain_id):
    """The same held simulator, each node its own process: its sim time (its status file) stops, and 5 s of
    wall time later the run stops as stalled; every process is gone and its log and status are kept."""
    from infante_missions.stack import run_processes

    scenario = load_scenario("seed_mpc_pulse")
    result = run_processes(scenario, "gs", tmp_path / "b", REPO / "scripts" / "start_node.py", domain_id=domain_id,
                           stall_s=5.0, sim_overrides={"command_period_s": 0.05, "lockstep_hold_s": 3600.0})
    assert not result.completed and result.stop_reason.startswith("stalled: sim time stayed at 0.05 s for 5 s")
    assert sorted(p.name for p in (tmp_path / "logs").iterdir()) == [
        "gs_gs.log", "gs_gs_status.json", "gs_guidance.log", "gs_recorder.log", "gs_sim.log", "gs_sim_status.json"]
    assert result.sim_time_s == pytest.approx(0.05) and result.health.commands_applied == 1
    assert (tmp_path / "b" / "metadata.yaml").is_file()  # the recorder finished its bag on SIGINT


def test_a_foreign_command_publisher_stops_the_run_naming_it(ros, tmp_path):
    from rclpy.node import Node

    from infante_msgs.msg import ActuatorCommand
    from infante_ros import topics
    from infante_ros.qos import qos_from_spec

    foe = ros.add(Node("foe", context=ros.context))
    foe.create_publisher(ActuatorCommand, topics.ACTUATOR_COMMAND.name, qos_from_spec(topics.ACTUATOR_COMMAND))
    result = run_in_process(short("circle_depth", 600.0), "gs", tmp_path / "b", domain_id=ros.domain_id)
    assert not result.completed and "2 publishers have matched /infante/actuator_command" in result.stop_reason
    # named once the graph knows the intruder's node; DDS matches its writer first, and in one order of this
    # file's tests the graph had not learnt the name 5 s later: the refusal stands and says so
    assert "/foe" in result.stop_reason or "1 publisher(s) whose node is not yet named" in result.stop_reason
    assert (tmp_path / "b" / "metadata.yaml").is_file()  # the bag is finished all the same


def test_another_stack_on_the_domain_stops_the_run_naming_its_nodes(ros, tmp_path):
    from rclpy.node import Node

    ros.add(Node("infante_guidance", context=ros.context))  # what another stack's guidance looks like
    result = run_in_process(short("circle_depth", 600.0), "gs", tmp_path / "b", domain_id=ros.domain_id)
    assert not result.completed and "another INFANTE stack" in result.stop_reason
    assert "/infante_guidance" in result.stop_reason


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_while_it_gets_ready_ends_it_with_one_line(tmp_path, sig, domain_id):
    """A Ctrl-C in the first second (the imports, the domain probe): exit 130, one line, no traceback, no run left."""
    import signal
    import time

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    claim, fds = claim_args(domain_id)
    proc = subprocess.Popen([sys.executable, str(REPO / "scripts" / "run_mission.py"), "--scenario", "circle_depth",
                             "--controller", "both", "--out", str(tmp_path), *claim], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, pass_fds=fds,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(0.8)  # past the interpreter's start; the domain probe alone listens for a second after it
    proc.send_signal(getattr(signal, sig))
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, out + err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "run_mission.py: " in err, err
    if "nothing was recorded" in err:  # it had not started (the usual case): no run directory either
        assert not list(tmp_path.glob("circle_depth_*")), list(tmp_path.iterdir())


@pytest.mark.slow  # > 10 s; still part of make test
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_signal_ends_a_mission_cleanly_with_the_report_of_what_ran(tmp_path, sig, domain_id):
    """Exit 130, no traceback, the bag finished, and the report covers the run that was cut."""
    import json
    import signal
    import time

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    claim, fds = claim_args(domain_id)
    proc = subprocess.Popen([sys.executable, str(REPO / "scripts" / "run_mission.py"), "--scenario", "circle_depth",
                             "--controller", "both", "--out", str(tmp_path), *claim], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, pass_fds=fds)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not list(tmp_path.glob("*/bag_mpc/*.mcap")):
        time.sleep(0.2)
    time.sleep(3.0)  # a few seconds into the MPC run
    proc.send_signal(getattr(signal, sig))
    out, err = proc.communicate(timeout=300)  # generous: a loaded machine writes the report slowly
    assert proc.returncode == 130, out + err
    assert "Traceback" not in err and "RCLError" not in err, err
    run_dir = next(tmp_path.glob("circle_depth_*"))
    assert (run_dir / "bag_mpc" / "metadata.yaml").is_file() and not (run_dir / "bag_gs").exists()
    metrics = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
    assert list(metrics) == ["mpc"] and metrics["mpc"]["completed"] is False
    assert "stopped on request" in metrics["mpc"]["stop_reason"] and (run_dir / "report.html").is_file()


@pytest.mark.parametrize("name, controller", [("seed_turning_circle", "open_loop"), ("circle_depth", "mpc"),
                                              ("seed_gs_dive_200m", "gs"), ("nav_circle_depth", "mpc")])
def test_a_bag_declares_exactly_the_topics_its_run_publishes(ros, tmp_path, name, controller):
    """No topic listed empty (a truth run had the sensors and the truth at 0 messages, blanking plots):
    the bag's topics are run_topics' list, and each of them has messages."""
    from infante_bag.bag_reader import summary
    from infante_missions.scenario import run_topics

    scenario = dataclasses.replace(load_scenario(name), duration_s=3.0)
    result = run_in_process(scenario, controller, tmp_path / "bag", domain_id=ros.domain_id)
    assert result.completed, result.stop_reason
    counts = {t["topic"]: t["count"] for t in summary(tmp_path / "bag")["topics"]}
    declared = run_topics(scenario, controller)
    assert sorted(counts) == sorted(declared), (sorted(set(counts) ^ set(declared)))
    # GNSS has a fix only at the surface (these runs stay below it): the one topic that may stay empty
    assert all(counts[t] > 0 for t in declared if t != "/infante/gnss"), {t: c for t, c in counts.items() if not c}
