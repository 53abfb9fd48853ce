"""scripts/inspect_bag.py: info, metrics, plot, export and recover on a real run's bag."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from infante_missions.scenario import load_scenario
from infante_missions.stack import run_in_process

REPO = Path(__file__).resolve().parent.parent
SCRIPT = str(REPO / "scripts" / "inspect_bag.py")


@pytest.fixture
def bag(ros, tmp_path):
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=20.0)
    run_in_process(scenario, "gs", tmp_path / "run", domain_id=ros.domain_id)
    return tmp_path / "run"


def inspect(*args) -> str:
    done = subprocess.run([sys.executable, SCRIPT, *map(str, args)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_every_command(bag, tmp_path):
    info = inspect("info", bag)
    assert "/infante/odometry" in info and "2001" in info and "100.0" in info
    inspect("metrics", bag, "--json", tmp_path / "m.json")
    metrics = json.loads((tmp_path / "m.json").read_text())
    for key in ("depth_iae_m_s", "depth_overshoot_pct", "settling_time_s", "steady_state_error_m", "bow_rms_rad",
                "bow_rate_peak_rad_s", "bow_saturation_time_s", "cross_track_rms_m", "pitch_max_abs_rad"):
        assert key in metrics
    plots = inspect("plot", bag, "--out", tmp_path / "plots")
    pngs = sorted(p.name for p in (tmp_path / "plots").glob("*.png"))
    assert {"depth.png", "pitch.png", "heading.png", "fins.png", "speed.png", "track.png"} <= set(pngs)
    assert "wrote" in plots
    assert all((tmp_path / "plots" / p).stat().st_size > 10_000 for p in pngs)
    inspect("export", bag, "--csv", tmp_path / "csv")
    header = (tmp_path / "csv" / "odometry.csv").read_text().splitlines()
    assert header[0].startswith("t,x,y,z") and len(header) == 2002
    out = inspect("recover", bag / "run_0.mcap", "--out", tmp_path / "recovered")
    assert "recovered" in out
    assert "2001" in inspect("info", tmp_path / "recovered")


def test_diff_tells_identical_runs_from_different_ones(bag, ros, tmp_path):
    """Two lockstep runs of one scenario are identical (wall-clock solve times left out); another
    controller's run differs, and the tool says where; exit 0 / 1 / 2 (unreadable)."""
    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=20.0)
    run_in_process(scenario, "gs", tmp_path / "again", domain_id=ros.domain_id)
    run_in_process(scenario, "mpc", tmp_path / "other", domain_id=ros.domain_id)
    same = inspect("diff", bag, tmp_path / "again")
    assert "the bags are identical" in same and "solve_time_us" in same
    done = subprocess.run([sys.executable, SCRIPT, "diff", bag, tmp_path / "other"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 1 and "the bags differ" in done.stdout
    differing = [line.split()[0] for line in done.stdout.splitlines() if "differ from" in line]
    assert "/infante/actuator_command" in differing
    # each difference named with its size: the two controllers' rudders differ by more than 1e-4 rad
    from infante_bag.bag_diff import diff_bags

    sizes = {r.topic: r.largest_differences for r in diff_bags(bag, tmp_path / "other")}
    assert sizes["/infante/actuator_command"]["rudder_rad"] > 1e-4
    assert "header.stamp.sec" not in sizes["/infante/actuator_command"]  # the same instants
    assert list(sizes["/infante/actuator_command"].values()) == sorted(sizes["/infante/actuator_command"].values(),
                                                                      reverse=True)
    assert "rudder_rad: max |A - B|" in done.stdout
    broken = tmp_path / "broken.mcap"
    broken.write_bytes((bag / "run_0.mcap").read_bytes()[:5000])
    done = subprocess.run([sys.executable, SCRIPT, "diff", bag, broken], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "Traceback" not in done.stderr and "recover" in done.stderr
