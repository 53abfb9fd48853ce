"""Bad input from a user: one line naming the field and the value, a non-zero exit, nothing left behind."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import claim_args

REPO = Path(__file__).resolve().parent.parent
RUN = str(REPO / "scripts" / "run_mission.py")
NODE = str(REPO / "scripts" / "start_node.py")

BASE = """name: {name}
duration_s: {duration}
controllers: [gs]
initial: {{depth_m: 10}}
"""


#: This run's DDS domain (the session's, which this process has claimed): a script that gets as far as
#: ROS runs there, never on a fixed domain another run may have taken.
RUN_DOMAIN: list[int] = []


@pytest.fixture(autouse=True)
def _run_domain(domain_id):
    RUN_DOMAIN[:] = [domain_id]


def call(*args, cwd=None, domain_id: int = 0) -> subprocess.CompletedProcess:
    domain = domain_id or RUN_DOMAIN[0]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    claim, fds = claim_args(domain) if str(args[0]).endswith(("run_mission.py", "start_node.py")) else ([], ())
    return subprocess.run([sys.executable, *map(str, args), *claim], capture_output=True, text=True, timeout=120,
                          env=env, cwd=cwd, pass_fds=fds)


def assert_one_line_error(done: subprocess.CompletedProcess, *needles: str) -> None:
    assert done.returncode not in (0, None), done.stdout + done.stderr
    lines = [line for line in done.stderr.strip().splitlines() if not line.startswith("[INFO]")]  # node logs
    err = "\n".join(lines)
    assert "Traceback" not in err, err
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in err, err


def scenario(tmp_path: Path, extra: str = "", name: str = "bad", duration: str = "5") -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(BASE.format(name=name, duration=duration) + extra, encoding="utf-8")
    return path


@pytest.mark.parametrize(("extra", "needles"), [
    ("guidance: {depth_profile: steps, depth_steps: 5}\n", ("guidance.depth_steps", "5")),
    ("guidance: {depth_profile: steps, depth_steps: abc}\n", ("guidance.depth_steps", "abc")),
    ("mpc: {preset: bogus}\n", ("mpc.preset", "bogus", "tuned")),
    ("mpc: {preset: [tuned]}\n", ("mpc.preset", "['tuned']")),
    ("mpc: {preset: tuned, horizon: 3}\n", ("mpc.horizon", "known", "mpc.preset")),
    ("gs: {gain: 3}\n", ("gs.gain",)),
    ("guidance: {depth_rating_m: 11000.0, depth_m: 5000.0}\n", ("depth_rating_m = 11000.0", "500 m")),
])
def test_bad_scenario_fields(tmp_path, extra, needles):
    out = tmp_path / "out"
    done = call(RUN, "--scenario", scenario(tmp_path, extra), "--controller", "gs", "--out", out)
    assert_one_line_error(done, *needles)
    assert not out.exists() or not any(out.iterdir())  # no half-made run directory


def test_numbers_are_numbers_and_names_are_ascii(tmp_path):
    done = call(RUN, "--scenario", scenario(tmp_path, duration="1e12"), "--out", tmp_path / "o")
    assert_one_line_error(done, "duration_s = 1000000000000.0 is outside")  # read as a number, then bounded
    done = call(RUN, "--scenario", scenario(tmp_path, name="ñandú"), "--out", tmp_path / "o")
    assert_one_line_error(done, "name must be ASCII", "ñandú")


def test_bad_command_lines(tmp_path):
    out = tmp_path / "out"
    assert_one_line_error(call(RUN, "--scenario", "circle_depth", "--mpc-preset", "bogus", "--out", out),
                          "--mpc-preset", "bogus")
    assert not out.exists()
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert_one_line_error(call(RUN, "--scenario", "circle_depth", "--out", a_file), "--out", "not a directory")
    assert_one_line_error(call(RUN, "--scenario", "circle_depth", "--out", a_file / "below"), "--out")
    assert_one_line_error(call(RUN, "--scenario", tmp_path), "is a directory")
    assert_one_line_error(call(RUN, "--scenario", "no_such_scenario"), "no scenario named 'no_such_scenario'")
    assert_one_line_error(call(RUN, "--scenario", tmp_path / "missing.yaml"), "no scenario file")
    listed = call(RUN, "--list")
    assert listed.returncode == 0 and "circle_depth" in listed.stdout.split()


@pytest.mark.parametrize(("args", "needles"), [
    (("sim", "--param", "dt_s:=1"), ("dt_s", "'1'", "DOUBLE")),
    (("sim", "--param", "dt_s:=5.0"), ("dt_s", "5.0")),
    (("sim", "--param", "dt_sec:=0.01"), ("unknown parameter", "dt_sec", "dt_s")),
    (("gs", "--param", "bank_file:=/nonexistent/bank.json"), ("/nonexistent/bank.json",)),
    (("mpc", "--param", "preset:=bogus"), ("bogus", "tuned")),
])
def test_bad_node_parameters(args, needles, domain_id):
    assert_one_line_error(call(NODE, *args, domain_id=domain_id), *needles)


@pytest.fixture
def small_mount(tmp_path):
    """A mount point factory (tmpfs, root only): (options) -> path; unmounted afterwards."""
    mounted = []

    def make(options: str) -> Path:
        point = tmp_path / f"mnt{len(mounted)}"
        point.mkdir()
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)], capture_output=True)
        if done.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({done.stderr.decode().strip()})")
        mounted.append(point)
        return point

    yield make
    for point in mounted:
        subprocess.run(["umount", str(point)], capture_output=True)


def test_a_full_disk_stops_the_run_with_one_line_and_leaves_a_recoverable_bag(small_mount, tmp_path, domain_id):
    """200 KiB of disk: the recorder says once that it stopped, the run stops (exit 3) naming the
    unfinished bag and how to salvage it; no rclpy callback traceback; recover gets the messages back."""
    full = small_mount("size=200k")
    done = call(RUN, "--scenario", "circle_depth", "--controller", "gs", "--duration", "60", "--out", full,
                domain_id=domain_id)
    assert done.returncode == 3, done.stderr
    assert "Traceback" not in done.stderr and "Error occurred at" not in done.stderr
    assert "No space left on device" in done.stderr and "inspect_bag.py recover" in done.stderr
    (mcap,) = full.glob("*/bag_gs/bag_gs_0.mcap")
    salvaged = call(REPO / "scripts" / "inspect_bag.py", "recover", mcap, "--out", tmp_path / "salvaged")
    assert salvaged.returncode == 0, salvaged.stderr
    assert "recovered" in salvaged.stdout and (tmp_path / "salvaged" / "metadata.yaml").is_file()


def test_a_read_only_out_is_one_line(small_mount, domain_id):
    read_only = small_mount("size=1m,ro")
    assert_one_line_error(call(RUN, "--scenario", "circle_depth", "--controller", "gs", "--out", read_only,
                               domain_id=domain_id), "--out", "Read-only file system")
