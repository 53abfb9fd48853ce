"""Monte Carlo campaigns: files validated, runs reproducible by construction, the same results on the
embedded and on an external dask cluster, a killed worker losing and duplicating nothing, resumable
Parquet results, the report's statistics."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from infante_missions.campaign import (
    WHERE_AND_WHEN,
    CampaignError,
    campaign_from_document,
    draw_run,
    load_campaign,
    run_one,
)
from infante_missions.campaign_engine import (
    RESULTS_DIR,
    CampaignRunError,
    ResultStore,
    close,
    open_client,
    read_results,
    run_campaign,
    summarize,
)

REPO = Path(__file__).resolve().parent.parent
SHORT_SCENARIO = """
name: mc_short
description: a 4 m depth change at t = 2 s, 14 s long (the tests' campaign)
duration_s: 14
controllers: [mpc, gs]
initial: {depth_m: 10.0, speed_mps: 2.0, heading_rad: 0.0}
guidance: {path: none, heading_rad: 0.0, depth_profile: step, depth_m: 10.0, depth_final_m: 14.0, depth_start_s: 2.0,
           speed_mps: 2.0}
"""


def _campaign(tmp_path: Path, runs: int = 4, **dispersions):
    scenario = tmp_path / "mc_short.yaml"
    scenario.write_text(SHORT_SCENARIO, encoding="utf-8")
    doc = {"name": "test", "runs": runs, "seed": 11, "scenarios": [str(scenario)], "controllers": ["mpc", "gs"],
           "dispersions": {"hydrodynamics_rel": 0.2, "current_max_mps": 0.3, "current_gm_sigma_mps": 0.02,
                           "fin_lag_rel": 0.3, "speed_rel": 0.1, **dispersions},
           "criteria": {"depth_overshoot_pct": {"max": 5.0}, "pitch_max_abs_rad": {"max": 0.35}}}
    return campaign_from_document(doc, str(tmp_path / "test.yaml"))


def _by_key(table: pa.Table) -> dict:
    return {(r["scenario"], r["controller"], r["index"]): {k: v for k, v in r.items() if k not in WHERE_AND_WHEN}
            for r in table.to_pylist()}


def _same(a: dict, b: dict) -> list:
    """Keys whose rows differ (NaN equals NaN)."""
    def eq(x, y):
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))

    assert a.keys() == b.keys()
    return [k for k in a if not all(eq(a[k][c], b[k][c]) for c in a[k])]


# ----------------------------------------------------------------------------- files
def test_the_default_campaign_file_loads_and_keeps_the_old_goals():
    campaign = load_campaign("default")
    assert campaign.runs == 200 and campaign.controllers == ("mpc", "gs")
    assert campaign.criteria == {"depth_overshoot_pct": {"max": 5.0}, "steady_state_error_m": {"max": 0.1},
                                 "pitch_max_abs_rad": {"max": 0.35}}
    assert load_campaign("wide").dispersions["fin_lag_rel"] == 0.3


@pytest.mark.parametrize("change, field", [
    ({"runs": 0}, "runs"), ({"runs": 2.5}, "runs"), ({"seed": -1}, "seed"), ({"colour": 1}, "colour"),
    ({"scenarios": ["no_such_scenario"]}, "scenarios[0]"), ({"controllers": ["mpc", "pid"]}, "controllers"),
    ({"dispersions": {"hydrodynamics_rel": 2.0}}, "dispersions.hydrodynamics_rel"),
    ({"dispersions": {"hydro": 0.1}}, "dispersions.hydro"),
    ({"dispersions": {"noise": {"depth_m": -1}}}, "dispersions.noise.depth_m"),
    ({"criteria": {"overshoot": {"max": 5}}}, "criteria.overshoot"),
    ({"criteria": {"depth_overshoot_pct": {"max": "5"}}}, "criteria.depth_overshoot_pct.max"),
    ({"criteria": {"depth_overshoot_pct": {}}}, "criteria.depth_overshoot_pct"),
])
def test_a_bad_campaign_file_is_refused_naming_the_field_and_the_value(change, field):
    doc = {"name": "x", "scenarios": ["mc_depth_step"], "criteria": {"depth_overshoot_pct": {"max": 5.0}}} | change
    with pytest.raises(CampaignError) as err:
        campaign_from_document(doc, "x.yaml")
    assert field in str(err.value) and "\n" not in str(err.value)


def test_the_script_says_one_line_and_exits_2_on_a_bad_campaign(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nscenarios: [mc_depth_step]\nruns: -3\ncriteria: {pitch_max_abs_rad: {max: 1}}\n")
    proc = subprocess.run([sys.executable, str(REPO / "scripts" / "robustness.py"), str(bad), "--out",
                           str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "runs" in proc.stderr and "-3" in proc.stderr
    assert "Traceback" not in proc.stderr


# ----------------------------------------------------------------------------- reproducibility
@pytest.mark.parametrize("delay_s", [0.3, 1.5])
def test_a_ctrl_c_at_any_moment_is_one_line_and_exit_130(tmp_path, delay_s):
    """Early (the imports: scripts/_common.exit_with) or late (the campaign's own handler): no traceback."""
    proc = subprocess.Popen([sys.executable, str(REPO / "scripts" / "robustness.py"), "--runs", "40", "--out",
                             str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(delay_s)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 130, out + err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "robustness.py: " in err, err


def test_a_runs_draw_depends_on_its_index_only(tmp_path):
    campaign = _campaign(tmp_path, runs=5)
    forward = [draw_run(campaign, i) for i in range(5)]
    backward = [draw_run(dataclasses.replace(campaign, runs=500), i) for i in reversed(range(5))][::-1]
    assert forward == backward
    assert len({d.mass_factor for d in forward}) == 5  # and the runs differ
    assert draw_run(dataclasses.replace(campaign, seed=12), 0) != forward[0]


def test_a_run_gives_the_same_row_whatever_ran_before_it(tmp_path):
    campaign = _campaign(tmp_path, runs=3)
    first = run_one(campaign, "mc_short", "gs", 2)
    run_one(campaign, "mc_short", "mpc", 0)
    again = run_one(campaign, "mc_short", "gs", 2)
    assert _same({1: {k: v for k, v in first.items() if k not in WHERE_AND_WHEN}},
                 {1: {k: v for k, v in again.items() if k not in WHERE_AND_WHEN}}) == []


# ----------------------------------------------------------------------------- engines
def _external_cluster(tmp_path: Path, workers: int = 2):
    """A ``dask scheduler`` and ``workers`` ``dask worker`` processes (no nanny), on 127.0.0.1."""
    file = tmp_path / "scheduler.json"
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    dask = str(Path(sys.executable).with_name("dask"))
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(file)], env=env, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not file.is_file() and time.monotonic() < deadline:
        time.sleep(0.2)
    address = json.loads(file.read_text())["address"]
    procs = [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                               "--host", "127.0.0.1", "--name", f"w{i}"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL) for i in range(workers)]
    return address, scheduler, procs


def _stop(*procs):
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


def _wait_for_workers(client, n: int, timeout_s: float = 60.0) -> None:
    client.wait_for_workers(n, timeout=timeout_s)


@pytest.fixture(scope="module")
def embedded_results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("embedded")
    campaign = _campaign(tmp, runs=6)
    client, owned = open_client(None, 2)
    try:
        outcome = run_campaign(campaign, tmp / "out", client, progress=False)
    finally:
        close(client, owned)
    assert outcome.errors == [] and outcome.ran == 12 and outcome.workers == 2
    return campaign, outcome.table, tmp


def test_the_embedded_cluster_runs_every_run_once(embedded_results):
    campaign, table, _ = embedded_results
    assert table.num_rows == len(campaign.run_keys()) == 12
    assert len(set(table.column("worker").to_pylist())) == 2  # both workers took runs
    summary = summarize(table, campaign)
    for c in ("mpc", "gs"):
        assert 0 <= summary[f"mc_success_ci95_{c}"][0] <= summary[f"mc_success_{c}"] <= summary[
            f"mc_success_ci95_{c}"][1] <= 1
    assert summary["mc_runs"] == 6


def test_an_external_scheduler_gives_the_same_result_for_every_run_even_when_a_worker_is_killed(
        embedded_results, tmp_path):
    campaign, embedded, _ = embedded_results
    address, scheduler, workers = _external_cluster(tmp_path)
    killed = {}
    try:
        client, owned = open_client(address, 0)
        _wait_for_workers(client, 2)

        def kill_one(part: Path) -> None:
            if not killed:  # after the first part is on disk: SIGKILL a worker busy with runs
                workers[0].kill()
                workers[0].wait(timeout=20)
                killed["after"] = part

        try:
            outcome = run_campaign(campaign, tmp_path / "out", client, progress=False, flush_s=0.0,
                                   on_part=kill_one)
        finally:
            close(client, owned)
    finally:
        _stop(*workers, scheduler)
    assert killed, "the campaign ended before a worker could be killed"
    assert outcome.errors == [] and outcome.skipped == 0
    raw = pa.concat_tables([pq.read_table(p) for p in sorted((tmp_path / "out" / RESULTS_DIR).glob("part-*.parquet"))])
    keys = list(zip(raw.column("scenario").to_pylist(), raw.column("controller").to_pylist(),
                    raw.column("index").to_pylist()))
    assert len(keys) == len(set(keys)) == 12, "a run was lost or written twice"
    assert _same(_by_key(embedded), _by_key(outcome.table)) == []


def test_a_rerun_skips_what_is_on_disk_and_redoes_only_a_lost_part(embedded_results, tmp_path):
    campaign, embedded, tmp = embedded_results
    out = tmp_path / "out"
    store = ResultStore(out / RESULTS_DIR, campaign)
    rows = embedded.to_pylist()
    store.append(rows[:7])
    store.append(rows[7:])
    (out / RESULTS_DIR / ".part-dead.parquet.tmp").write_bytes(b"half a part")  # a writer that died
    parts = sorted((out / RESULTS_DIR).glob("part-*.parquet"))
    parts[-1].unlink()  # the last part lost: its 5 runs are redone, nothing else
    client, owned = open_client(None, 1)
    try:
        outcome = run_campaign(campaign, out, client, progress=False)
        assert (outcome.skipped, outcome.ran) == (7, 5)
        again = run_campaign(campaign, out, client, progress=False)
        assert (again.skipped, again.ran) == (12, 0)
        more = run_campaign(dataclasses.replace(campaign, runs=7), out, client, progress=False)
        assert (more.skipped, more.ran) == (12, 2)  # raising runs extends the campaign
        with pytest.raises(CampaignRunError, match="another campaign"):
            run_campaign(dataclasses.replace(campaign, seed=99), out, client, progress=False)
    finally:
        close(client, owned)
    assert not list((out / RESULTS_DIR).glob(".part-*"))
    assert _same(_by_key(embedded), {k: v for k, v in _by_key(read_results(out / RESULTS_DIR)).items()
                                     if k[2] < 6}) == []


# ----------------------------------------------------------------------------- report
def test_the_report_names_the_parameter_that_drives_the_failures(embedded_results, tmp_path):
    from infante_missions.campaign_report import failure_drivers, write_report

    campaign, table, _ = embedded_results
    rows = table.to_pylist() * 5
    for i, r in enumerate(rows):  # plant a driver: the heavier half fails
        r = rows[i] = dict(r, index=i, mass_factor=1 + (i % 11 - 5) / 500)
        r["success"] = r["mass_factor"] <= 1.0
        r["margin"] = 0.5 + 50 * (r["mass_factor"] - 1) + 0.01 * (i % 3)
    planted = pa.Table.from_pylist(rows, schema=table.schema)
    drivers = failure_drivers(planted)
    assert drivers[0]["parameter"] == "mass_factor" and drivers[0]["rho_fail"] > 0.8
    html = write_report(planted, campaign, tmp_path, summarize(planted, campaign)).read_text()
    assert "Wilson 95 %" in html and "mass_factor" in html
    assert (tmp_path / "success.png").stat().st_size > 1000 and (tmp_path / "histograms.png").stat().st_size > 1000


def test_the_report_of_a_campaign_where_every_run_passes(embedded_results, tmp_path):
    """100 % success: the interval's upper end is 1 (rounded below it, the error bar went negative)."""
    from infante_missions.campaign_report import write_report

    campaign, table, _ = embedded_results
    rows = [dict(r, index=r["index"] + 6 * k, success=True, failed="") for k in range(34) for r in table.to_pylist()]
    passed = pa.Table.from_pylist(rows[:400], schema=table.schema)  # 200 per controller
    html = write_report(passed, campaign, tmp_path, summarize(passed, campaign)).read_text()
    assert "100.00 %" in html and (tmp_path / "success.png").is_file()


# ---------------------------------------------------------------- navigation in the campaigns (issue 25)
def _nav_campaign(sensors: dict | None) -> object:
    doc = {"name": "nav", "runs": 2, "seed": 3, "scenarios": ["nav_pressure_outliers"], "controllers": ["gs"],
           "dispersions": {"sensors": sensors} if sensors is not None else {},
           "criteria": {"depth_error_rms_m": {"max": 0.05}, "heading_error_rms_deg": {"max": 0.5}}}
    return campaign_from_document(doc)


def test_sensor_dispersions_are_drawn_last_and_leave_the_other_draws_as_they_were():
    plain, dispersed = _nav_campaign(None), _nav_campaign({"dvl.scale_noise": 0.5, "ahrs.heading_bias": 0.3})
    for index in range(3):
        a, b = draw_run(plain, index), draw_run(dispersed, index)
        assert (a.factors, a.current_ned, a.noise_seed) == (b.factors, b.current_ned, b.noise_seed)
        assert a.sensor_factors == {} and set(b.sensor_factors) == {"dvl.scale_noise", "ahrs.heading_bias"}
        assert 0.5 <= b.sensor_factors["dvl.scale_noise"] <= 1.5 and 0.7 <= b.sensor_factors["ahrs.heading_bias"] <= 1.3
    assert "sensors" not in plain.dispersions  # the fingerprint of a campaign without them is what it was


def test_a_run_of_a_navigation_campaign_flies_dispersed_sensors_and_reports_the_navigation():
    from infante_missions.campaign import dispersed_sensors
    from infante_sim.sensors import load_sensor_parameters

    campaign = _nav_campaign({"dvl.scale_noise": 0.5})
    draw = draw_run(campaign, 0)
    sensors = dispersed_sensors(draw)
    nominal = load_sensor_parameters()
    assert sensors.dvl.scale_noise == pytest.approx(nominal.dvl.scale_noise * draw.sensor_factors["dvl.scale_noise"])
    assert sensors.dvl.offset_noise == nominal.dvl.offset_noise
    row = run_one(campaign, "nav_pressure_outliers", "gs", 0)
    assert row["success"], row["failed"]
    assert 0.0 < row["depth_error_rms_m"] < 0.05 and 0.0 < row["heading_error_rms_deg"] < 0.5
    assert 0.8 <= row["nees_in_band_fraction"] <= 1.0


@pytest.mark.parametrize("sensors, needle", [
    ({"dvl.colour": 0.1}, "dispersions.sensors.dvl.colour is not a sensor figure"),
    ({"imu.rate_hz": 0.1}, "dispersions.sensors.imu.rate_hz is not a sensor figure"),
    ({"dvl.scale_noise": 1.5}, "dispersions.sensors.dvl.scale_noise = 1.5 is outside [0.0, 0.9]"),
])
def test_a_bad_sensor_dispersion_is_named(sensors, needle):
    with pytest.raises(CampaignError) as caught:
        _nav_campaign(sensors)
    assert needle in str(caught.value)
