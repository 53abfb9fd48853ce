"""Start-up in any order, honest verdicts, and the scripts' hygiene (issue 40).

The simulator holds its run at t = 0 until its first command is taken (the silence check starts
with the controller, no first command is dropped); a degraded run says so and exits 5; a Ctrl-C is
one line and exit 130 even when SIGINT was inherited ignored; a node of a run knows the run's claim
on the domain by an inherited descriptor, not by a variable anyone can set; strings from the wire
are escaped before they reach a log.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import claim_args
from rclpy.parameter import Parameter

from infante_missions.scenario import load_scenario, stack_parameters

REPO = Path(__file__).resolve().parent.parent
NODE = str(REPO / "scripts" / "start_node.py")


def _params(values: dict) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


def test_a_paced_run_holds_at_t_0_until_a_late_controller_answers_and_drops_nothing(ros):
    from infante_control.nodes.gs_node import GsNode
    from infante_control.nodes.guidance_node import GuidanceNode
    from infante_sim.sim_node import SimNode

    plan = stack_parameters(load_scenario("seed_mpc_pulse"), "gs", None)
    plan["sim"].update(mode="paced", real_time_factor=10.0, duration_s=2.0, wait_for_subscribers=0)
    sim = ros.add(SimNode(context=ros.context, parameter_overrides=_params(plan["sim"])))
    ros.spin_until(lambda: False, 1.5)  # nobody answers: the run holds (no safe command, nothing lost)
    assert sim.started and sim.first_command_pending and sim.sim.time == 0.0 and not sim.lost
    sim_time = [Parameter("use_sim_time", value=True)]
    ros.add(GuidanceNode(context=ros.context, parameter_overrides=sim_time + _params(plan["guidance"])))
    ros.add(GsNode(context=ros.context, parameter_overrides=sim_time + _params(plan["gs"])))
    assert ros.spin_until(lambda: sim.finished, 120)
    status = sim.status()
    assert not sim.lost and status["applied_commands"] >= 15, status
    assert status["dropped_commands_during_run"] == 0 and status["safe_command_episodes"] == 0, status


@pytest.mark.parametrize("order", [("sim", "guidance", "gs"), ("gs", "guidance", "sim")])
def test_nodes_started_by_hand_in_any_order_fly_the_mission(tmp_path, domain_id, order):
    """Each node its own process, started one by one a second apart: the run holds until the controller
    answers, then flies its 3 s; nothing missed or dropped, the simulator exits 0."""
    plan = stack_parameters(load_scenario("seed_mpc_pulse"), "gs", None)
    plan["sim"].update(duration_s=3.0, wait_for_subscribers=0, status_file=str(tmp_path / "sim.json"))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    claim, fds = claim_args(domain_id)
    procs = {}
    try:
        for name in order:
            args = [sys.executable, NODE, name, *claim]
            for key, value in plan[name].items():
                args += ["--param", f"{key}:={str(value).lower() if isinstance(value, bool) else value}"]
            procs[name] = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                           text=True, pass_fds=fds)
            time.sleep(1.0)
        assert procs["sim"].wait(timeout=300) == 0, procs["sim"].stderr.read()[-2000:]
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in procs.values():
            proc.wait(timeout=30)
    from infante_ros.status_file import read_status_file

    status = read_status_file(tmp_path / "sim.json")
    assert status["finished"] and status["sim_time_s"] == pytest.approx(3.0), status
    assert status["missed_commands"] == status["dropped_commands_during_run"] == 0, status
    assert status["safe_command_episodes"] == 0 and status["applied_commands"] == 30, status


def test_a_run_in_which_the_safe_command_flew_is_degraded_and_exits_5(ros, tmp_path):
    """An open-loop controller that answers every 0.1 s against a 0.05 s command timeout: the simulator's
    safe command flies between its commands; the run completes, counts it, and its verdict is 5."""
    import dataclasses

    from infante_missions.stack import run_in_process
    from infante_missions.verdict import EXIT_DEGRADED, exit_code

    scenario = dataclasses.replace(load_scenario("seed_turning_circle"), duration_s=3.0)
    result = run_in_process(scenario, "open_loop", tmp_path / "bag", domain_id=ros.domain_id,
                            sim_overrides={"command_timeout_s": 0.05})
    assert result.completed and result.health.safe_command_episodes >= 20, result.health
    assert result.degraded and "the safe command flew" in result.health.degraded_reasons[0]
    assert exit_code(result.completed, result.health) == EXIT_DEGRADED
    sys.path.insert(0, str(REPO / "scripts"))
    import run_mission

    runs = {"open_loop": {"completed": True, "health": result.health}}
    assert run_mission.verdict(runs, interrupted=False) == EXIT_DEGRADED
    runs["other"] = {"completed": False, "health": None}  # a failed run outweighs a degraded one
    assert run_mission.verdict(runs, interrupted=False) == 3


@pytest.mark.parametrize("disposition", ["default", "ignored"])
def test_a_ctrl_c_while_a_node_runs_is_one_line_and_130_even_when_sigint_came_ignored(domain_id, disposition):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    claim, fds = claim_args(domain_id)
    handler = signal.SIG_IGN if disposition == "ignored" else signal.SIG_DFL
    proc = subprocess.Popen([sys.executable, NODE, "guidance", *claim], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, pass_fds=fds,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, handler))
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, (proc.returncode, err[-1000:])
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("[")]  # not the node's log
    assert lines == ["infante_guidance: interrupted"], err[-1000:]


@pytest.mark.parametrize("delay", [0.05, 0.3])
def test_a_ctrl_c_while_a_script_imports_is_one_line_and_130(delay):
    proc = subprocess.Popen([sys.executable, str(REPO / "scripts" / "linearize.py"), "--table"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # it had finished (a fast machine): nothing to interrupt
        return
    assert proc.returncode == 130 and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


def test_the_domain_range_is_ros2s_and_one_line_outside_it():
    from infante_core.errors import InputError

    from infante_ros.discovery import parse_domain

    assert parse_domain("150") == 150 and parse_domain(232) == 232 and parse_domain(0) == 0
    for bad in ("233", "-1", "abc", "1e3"):
        with pytest.raises(InputError, match="0..232"):
            parse_domain(bad)
    done = subprocess.run([sys.executable, str(REPO / "scripts" / "run_mission.py"), "--scenario", "circle_depth",
                           "--domain-id", "233"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.strip().startswith("run_mission.py: ") and \
        len(done.stderr.strip().splitlines()) == 1, done.stderr
    env = dict(os.environ, ROS_DOMAIN_ID="250")
    done = subprocess.run([sys.executable, NODE, "guidance"], capture_output=True, text=True, timeout=60, env=env)
    assert done.returncode == 2 and "ROS_DOMAIN_ID must be an integer in 0..232, got '250'" in done.stderr


def test_only_an_inherited_claim_lets_a_node_skip_the_look_for_a_second_stack(domain_id, tmp_path):
    from infante_ros.discovery import claim_fd, holds_claim

    fd = claim_fd(domain_id)
    if fd is None:
        pytest.skip("this run was given its ROS_DOMAIN_ID and holds no claim on it")
    code = ("import sys; from infante_ros.discovery import holds_claim; "
            f"print(holds_claim({fd}, {domain_id}), holds_claim({fd}, {domain_id + 1}), holds_claim(999, {domain_id}))")
    inherited = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, pass_fds=(fd,))
    assert inherited.stdout.split() == ["True", "False", "False"], inherited.stderr
    not_passed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert not_passed.stdout.split() == ["False", "False", "False"]
    own = ("import os; from infante_ros.discovery import holds_claim, lock_path; "  # the lock file opened anew:
           f"fd = os.open(lock_path({domain_id}), os.O_RDWR); print(holds_claim(fd, {domain_id}))")  # not held by it
    assert subprocess.run([sys.executable, "-c", own], capture_output=True, text=True).stdout.split() == ["False"]
    other = tmp_path / "other.lock"
    other.write_text("")
    with open(other) as stream:  # a descriptor of another file is no claim, even one that can be locked
        assert not holds_claim(stream.fileno(), domain_id)


def test_strings_from_the_wire_are_escaped_before_they_are_logged(ros):
    from infante_core.samples import ActuatorSample
    from infante_core.stamps import RefusalLog
    from rclpy.serialization import serialize_message

    from infante_ros.conversions import command_to_ros
    from infante_sim.sim_node import SimNode

    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[Parameter("wait_for_first_command", value=False)]))
    lines = []
    sim._refusal_log = RefusalLog(lines.append)
    forged = "gs\n[ERROR] [0.0] [infante_sim]: vehicle lost\x1b[2J"
    sim._on_command(serialize_message(command_to_ros(ActuatorSample(99.0, 0.0, 0.0, 0.0, 0.0, forged))))
    assert len(lines) == 1 and "\n" not in lines[0] and "\x1b" not in lines[0], lines
    assert "'gs\\n[ERROR] [0.0] [infante_sim]: vehicle lost\\x1b[2J'" in lines[0]


def test_a_reset_is_logged_with_its_numbers(ros):
    from infante_msgs.srv import ResetSimulation
    from infante_sim.sim_node import SimNode

    sim = ros.add(SimNode(context=ros.context, parameter_overrides=[Parameter("allow_reset", value=True),
                                                                     Parameter("initial_depth_m", value=10.0)]))
    logged = []
    logger = sim.get_logger()
    logger.warning = lambda message, **_: logged.append(message)
    response = sim._on_reset(ResetSimulation.Request(depth_m=300.0, surge_speed_mps=2.0, heading_rad=0.0),
                             ResetSimulation.Response())
    assert response.success and sim.resets == 1
    assert any("reset by a service call" in m and "moved 290.0 m" in m and "depth 300.0" in m for m in logged), logged


GUARD = str(REPO / "scripts" / "_startup_guard.py")


def test_the_environment_s_start_up_guard_is_installed_and_current():
    assert subprocess.run([sys.executable, GUARD, "--check"], capture_output=True, text=True).returncode == 0


@pytest.mark.parametrize("disposition", ["default", "ignored"])
def test_a_sigint_during_the_environment_s_start_up_hooks_is_one_line_and_130(disposition):
    """A script finds the guard in place after the .pth hooks (its SIGINT is not lost, even when it came
    ignored), and the guard's SIGINT is one line and 130; any other program gets its disposition back."""
    handler = signal.SIG_IGN if disposition == "ignored" else signal.SIG_DFL
    run = dict(capture_output=True, text=True, timeout=60, preexec_fn=lambda: signal.signal(signal.SIGINT, handler))
    assert subprocess.run([sys.executable, GUARD, "--which"], **run).stdout.strip() == "_infante_interrupted"
    interrupted = subprocess.run([sys.executable, GUARD, "--self-interrupt"], **run)
    assert interrupted.returncode == 130
    assert interrupted.stderr.strip().splitlines() == [
        "_startup_guard.py: interrupted while starting; nothing was done"]
    probe = ("import os, signal; h = signal.getsignal(signal.SIGINT); "
             "print(h.__name__ if callable(h) else int(h), os.environ.get('_INFANTE_SIGINT_INHERITED'))")
    other = subprocess.run([sys.executable, "-c", probe], **run)
    # as inherited, and the hand-over variable does not leak to what runs after
    assert other.stdout.split() == ["1" if disposition == "ignored" else "default_int_handler", "None"], other.stdout


def test_a_script_outside_the_environment_says_so_in_one_line(tmp_path):
    """Without env.sh (the workspace's packages not on the path) a script names what to do, exit 2, no traceback."""
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    done = subprocess.run([sys.executable, str(REPO / "scripts" / "linearize.py"), "--table"], capture_output=True,
                          text=True, env=env, cwd=tmp_path, timeout=60)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.strip().splitlines() == [
        "linearize.py: the INFANTE environment is not active here: run `make setup` once, then "
        "`source scripts/env.sh` (or use the Makefile's targets)"]


def test_a_reader_that_goes_away_ends_a_script_quietly():
    """`linearize.py --table | head -1` (and inspect_bag.py): the broken pipe ends it without a traceback."""
    proc = subprocess.Popen([sys.executable, str(REPO / "scripts" / "linearize.py"), "--table"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()  # the reader is gone before the table is
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, 1) and "Traceback" not in err and "Broken pipe" not in err, err
