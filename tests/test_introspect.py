"""scripts/introspect.py against a running stack: what `ros2 node list / topic list / topic hz / topic echo /
param get` would say, and the stack goes on undisturbed while it is looked at."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from infante_missions.scenario import load_scenario
from infante_missions.stack import run_in_process

REPO = Path(__file__).resolve().parent.parent
SCRIPT = str(REPO / "scripts" / "introspect.py")


def look(domain_id: int, *args, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, SCRIPT, "--domain-id", str(domain_id), "--wait", "2", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def running_stack(domain_id):
    """circle_depth with gs, paced at 2x real time, on this worker's domain, until the test is done."""
    started, done, out = threading.Event(), threading.Event(), {}
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=600.0)

    def run():
        out["result"] = run_in_process(scenario, "gs", None, domain_id=domain_id,
                                       progress=lambda t: started.set() if t >= 1.0 else None,
                                       should_stop=done.is_set, sim_overrides={"mode": "paced",
                                                                               "real_time_factor": 2.0})

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    assert started.wait(120), "the stack did not start"
    yield domain_id
    done.set()
    thread.join(60)
    result = out["result"]
    assert "stopped on request" in result.stop_reason, result.stop_reason  # nothing it saw stopped it


def test_introspect_sees_the_nodes_topics_rates_messages_and_parameters(running_stack):
    domain = running_stack
    nodes = look(domain, "nodes")
    assert nodes.returncode == 0, nodes.stderr
    assert set(nodes.stdout.split()) >= {"/infante_sim", "/infante_guidance", "/infante_gs"}
    graph = look(domain, "graph")
    assert graph.returncode == 0, graph.stderr
    sim = graph.stdout.split("/infante_sim\n", 1)[1]
    assert "publishes  /infante/odometry [nav_msgs/msg/Odometry] (reliable, transient_local" in sim
    assert "publishes  /clock [rosgraph_msgs/msg/Clock] (best_effort, volatile" in sim
    hz = look(domain, "hz", "/infante/odometry", "--window", "150")
    assert hz.returncode == 0, hz.stderr
    last = hz.stdout.strip().splitlines()[-1]
    assert "100.00 Hz of sim time" in last and "150 messages" in last, last  # stamps: not the wall clock
    echo = look(domain, "echo", "infante/path")  # latched: the path published at start-up
    assert echo.returncode == 0, echo.stderr
    assert "frame_id: odom" in echo.stdout and "poses:" in echo.stdout
    mode = look(domain, "params", "infante_sim", "mode")
    assert mode.returncode == 0 and mode.stdout.strip() == "mode: 'paced'", (mode.stdout, mode.stderr)
    dump = look(domain, "params", "/infante_gs")
    assert dump.returncode == 0 and "/infante_gs:\n  ros__parameters:\n" in dump.stdout, dump.stderr
    assert "use_sim_time: true" in dump.stdout


def test_what_is_not_there_is_one_line_and_exit_1(running_stack):
    for args, needle in ((("echo", "/nosuch", "--timeout", "1"), "no topic '/nosuch'"),
                         (("params", "nosuch", "--timeout", "2"), "no node '/nosuch'"),
                         (("params", "infante_sim", "no_such_parameter"), "no parameter 'no_such_parameter'")):
        done = look(running_stack, *args)
        assert done.returncode == 1, (args, done.stdout, done.stderr)
        assert done.stderr.count("\n") == 1 and needle in done.stderr and "Traceback" not in done.stderr, done.stderr


def test_bad_arguments_are_one_line_and_exit_2():
    for args in (("hz", "/clock", "--window", "1"), ("echo", "/clock", "--count", "nan"), ("--wait", "-1", "nodes")):
        done = subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True, timeout=60)
        assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
