"""Running a campaign on ``dask.distributed`` and keeping its results in Parquet (no rclpy).

Engine: by default an embedded cluster (worker processes on this machine, one thread
each, bound to 127.0.0.1, TLS with a throw-away certificate, no HTTP server); with
``scheduler="tcp://HOST:PORT"`` the same campaign runs on a cluster started with
``dask scheduler`` and ``dask worker``. Workers run the pure core
(:func:`infante_missions.campaign.run_one`), never ROS. Each run is one task
keyed by (campaign fingerprint, scenario, controller, index); when a worker dies the
scheduler gives its tasks to another worker, and the client keeps the first result of each
key, so a killed worker loses nothing and duplicates nothing.

Results: a directory ``runs.parquet/`` of Parquet parts, one row per run (parameters,
metrics, pass/fail, wall time, worker), a part written every ``flush_s`` seconds as runs
finish (each part written to a temporary name and renamed: a part is whole or absent).
pyarrow, pandas, Polars and DuckDB read the directory as one table. A rerun of the same
campaign (same fingerprint; ``runs`` may grow) skips the runs already there; a different
campaign refuses to write into it.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from infante_core.errors import InfanteError

from infante_missions.campaign import DRAWN, HYDRODYNAMIC, METRICS, Campaign, run_one

RESULTS_DIR = "runs.parquet"
KEY = ("scenario", "controller", "index")
_STRINGS = ("campaign", "fingerprint", "scenario", "controller", "failed", "diverged", "worker")
_INTS = ("index", "seed")


class CampaignRunError(InfanteError, RuntimeError):
    """A campaign that cannot run or continue; the message says why in one line."""


def result_schema() -> pa.Schema:
    """The fixed schema of every result row (so every part, and every reader, agrees)."""
    names = (["campaign", "fingerprint", "scenario", "controller", "index", "seed"] + [f"f_{h}" for h in HYDRODYNAMIC]
             + list(DRAWN) + list(METRICS) + ["success", "failed", "diverged", "margin", "wall_s", "worker",
                                              "finished_unix"])
    fields = []
    for name in names:
        kind = pa.string() if name in _STRINGS else pa.int64() if name in _INTS else (
            pa.bool_() if name == "success" else pa.float64())
        fields.append(pa.field(name, kind, nullable=name in _STRINGS))
    return pa.schema(fields)


class ResultStore:
    """The campaign's rows on disk: a directory of whole Parquet parts (see the module docstring)."""

    def __init__(self, directory: Path, campaign: Campaign):
        self.directory = Path(directory)
        self.campaign = campaign
        self.schema = result_schema().with_metadata({"campaign": campaign.name, "fingerprint": campaign.fingerprint})
        if self.directory.exists() and not self.directory.is_dir():
            raise CampaignRunError(f"results path {self.directory} exists and is not a directory")
        self.directory.mkdir(parents=True, exist_ok=True)
        for stale in self.directory.glob(".part-*.tmp"):
            stale.unlink()  # a part whose writer died before the rename: its runs are redone
        table = read_results(self.directory)
        if table.num_rows:
            others = sorted(set(table.column("fingerprint").to_pylist()) - {campaign.fingerprint})
            if others:
                raise CampaignRunError(
                    f"{self.directory} holds results of another campaign (fingerprint {others[0]}, this one "
                    f"{campaign.fingerprint}): give another --out, or delete it to start over")
        self.done = {tuple(k) for k in zip(*(table.column(c).to_pylist() for c in KEY))} if table.num_rows else set()

    def append(self, rows: list[dict]) -> Path | None:
        """Write ``rows`` as one new part (atomically); returns its path (None when there are none)."""
        rows = [r for r in rows if (r["scenario"], r["controller"], r["index"]) not in self.done]
        if not rows:
            return None
        table = pa.Table.from_pylist(rows, schema=self.schema)
        name = f"part-{time.time_ns():020d}-{uuid.uuid4().hex[:8]}.parquet"
        tmp = self.directory / f".{name}.tmp"
        pq.write_table(table, tmp, compression="zstd")
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, self.directory / name)
        self.done.update((r["scenario"], r["controller"], r["index"]) for r in rows)
        return self.directory / name


def read_results(directory: Path) -> pa.Table:
    """Every row of a results directory as one table (the first of any duplicated run key)."""
    parts = sorted(Path(directory).glob("part-*.parquet"))
    if not parts:
        return result_schema().empty_table()
    table = pa.concat_tables([pq.read_table(p, schema=result_schema()) for p in parts])
    keys = list(zip(*(table.column(c).to_pylist() for c in KEY)))
    seen, keep = set(), []
    for i, key in enumerate(keys):
        if key not in seen:
            seen.add(key)
            keep.append(i)
    return table.take(keep) if len(keep) < len(keys) else table


@dataclasses.dataclass
class CampaignOutcome:
    """What a campaign call did: runs skipped (already on disk), run now, failed with an error, elapsed [s]."""

    skipped: int
    ran: int
    errors: list[str]
    elapsed_s: float
    workers: int
    table: pa.Table


def _quiet_dask() -> None:
    import dask

    # the worker's statistical profiler (it samples every thread's stack every 10 ms, for the
    # dashboard) cost a campaign run 10-30 % of its time: off; the dashboard, when asked for, lacks it
    dask.config.set({"distributed.worker.daemon": False, "distributed.admin.tick.limit": "10s",
                     "distributed.scheduler.allowed-failures": 3, "distributed.worker.profile.enabled": False})
    for name in ("distributed", "distributed.worker", "distributed.scheduler", "distributed.nanny",
                 "distributed.core", "distributed.comm", "tornado"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def open_client(scheduler: str | None, workers: int, timeout_s: float = 30.0, dashboard: bool = False):
    """A ``distributed.Client`` and what to close after it: an external scheduler, or an embedded cluster.

    The embedded cluster's workers are processes of one thread each (the pure core is
    single-threaded; BLAS threads are pinned to one), listening on 127.0.0.1 only, over TLS with
    a certificate made for this run, and with no HTTP server unless ``dashboard``
    (:mod:`infante_missions.private_cluster`): no other process can submit work to them.
    """
    _quiet_dask()
    from distributed import Client

    from infante_missions.private_cluster import private_cluster

    if scheduler:
        if not scheduler.startswith(("tcp://", "tls://", "inproc://", "ws://", "wss://")):
            raise CampaignRunError(f"--scheduler must be an address like tcp://HOST:PORT, got {scheduler!r}")
        try:
            client = Client(scheduler, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise CampaignRunError(f"cannot reach the scheduler at {scheduler} ({' '.join(str(exc).split())[:160]})"
                                   ) from exc
        return client, []
    if workers < 1:
        raise CampaignRunError(f"workers must be >= 1, got {workers}")
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    cluster, security = private_cluster(workers, dashboard=dashboard)
    return Client(cluster, security=security), [cluster]


def worker_count(client) -> int:
    """Worker processes the client's scheduler has now."""
    return len(client.scheduler_info(n_workers=-1)["workers"])


def warm_up(client) -> None:
    """Import the core and build both autopilots on every worker (what the first run would pay)."""
    client.run(_warm)


def _warm() -> None:
    """What a worker's first run would pay: the bank and preset read, every compiled kernel loaded.

    A second of flight of each controller loads the plant's, the MPC's and the GS's numba
    kernels from their disk cache (about 0.5 s a set), so that no run of the campaign pays it.
    """
    import dataclasses

    from infante_missions.campaign import _controller_parts, run_scenario_core
    from infante_missions.scenario import load_scenario

    _controller_parts("mpc", "tuned")
    _controller_parts("gs", "")
    second = dataclasses.replace(load_scenario("mc_depth_step"), duration_s=1.0)
    for controller in ("mpc", "gs"):
        run_scenario_core(second, controller)


def run_campaign(campaign: Campaign, out: Path, client, progress: bool = True, flush_s: float = 2.0,
                 on_part: Callable[[Path], None] | None = None, stop: Callable[[], bool] | None = None
                 ) -> CampaignOutcome:
    """Run every run of ``campaign`` not yet in ``out/runs.parquet`` on ``client``'s workers.

    ``on_part`` is called after each part is written (tests kill a worker there); ``stop``
    ends the campaign early (what has finished is kept).
    """
    from distributed import as_completed
    from tqdm import tqdm

    store = ResultStore(Path(out) / RESULTS_DIR, campaign)
    todo = [k for k in campaign.run_keys() if k not in store.done]
    skipped = len(campaign.run_keys()) - len(todo)
    start = time.perf_counter()
    errors: list[str] = []
    ran = 0
    if todo:
        shared = client.scatter(campaign, broadcast=True)
        futures = [client.submit(run_one, shared, s, c, i, key=f"infante-run-{campaign.fingerprint}-{s}-{c}-{i}",
                                 pure=False) for s, c, i in todo]
        buffer: list[dict] = []
        last_flush = time.monotonic()
        bar = tqdm(total=len(todo), disable=not progress, unit="run", smoothing=0.05,
                   desc=f"{campaign.name} ({skipped} already done)" if skipped else campaign.name)
        try:
            for future in as_completed(futures):
                try:
                    row = future.result()
                except Exception as exc:  # a bug in a run (not a divergence): reported, not stored, redone next time
                    errors.append(f"{future.key}: {type(exc).__name__}: {' '.join(str(exc).split())[:200]}")
                    row = None
                future.release()
                bar.update(1)
                if row is not None:  # one future per run key: a rescheduled task still finishes once
                    buffer.append(row)
                if buffer and time.monotonic() - last_flush >= flush_s:
                    part = store.append(buffer)
                    ran += len(buffer)
                    buffer, last_flush = [], time.monotonic()
                    if on_part and part:
                        on_part(part)
                if stop and stop():
                    break
        finally:
            if buffer:
                store.append(buffer)
                ran += len(buffer)
            bar.close()
            client.cancel([f for f in futures if not f.done()])
    return CampaignOutcome(skipped, ran, errors, time.perf_counter() - start, worker_count(client),
                           read_results(store.directory))


def close(client, owned: list) -> None:
    """Close the client and the embedded cluster it came with (if any)."""
    try:
        client.close()
    finally:
        for thing in owned:
            thing.close()


def summarize(table: pa.Table, campaign: Campaign) -> dict:
    """The JSON summary: success and its Wilson 95 % interval per controller (all scenarios) and per pair.

    Keys ``mc_runs`` (runs per scenario and controller), ``mc_success_<controller>`` and
    ``mc_success_ci95_<controller>`` ([low, high]); ``per_scenario`` and ``worst`` add detail.
    """
    from infante_missions.monte_carlo import wilson_interval

    rows = table.to_pylist()
    summary: dict = {"campaign": campaign.name, "fingerprint": campaign.fingerprint, "mc_runs": campaign.runs,
                     "criteria": campaign.criteria, "per_scenario": {}, "worst": {}}
    for controller in campaign.controllers:
        mine = [r for r in rows if r["controller"] == controller]
        if not mine:
            continue
        ok = sum(r["success"] for r in mine)
        low, high = wilson_interval(ok, len(mine))
        summary[f"mc_success_{controller}"] = round(ok / len(mine), 4)
        summary[f"mc_success_ci95_{controller}"] = [round(low, 4), round(high, 4)]
        summary[f"mc_completed_{controller}"] = len(mine)
        worst = sorted(mine, key=lambda r: -(r["margin"] if math.isfinite(r["margin"]) else 1e300))[:5]
        summary["worst"][controller] = [_brief(r, campaign) for r in worst]
        for scenario in campaign.scenarios:
            pair = [r for r in mine if r["scenario"] == scenario.name]
            if pair:
                ok = sum(r["success"] for r in pair)
                low, high = wilson_interval(ok, len(pair))
                summary["per_scenario"][f"{scenario.name}/{controller}"] = {
                    "runs": len(pair), "success": round(ok / len(pair), 4), "ci95": [round(low, 4), round(high, 4)]}
    return summary


def _brief(row: dict, campaign: Campaign) -> dict:
    keep = ["scenario", "index", "margin", "failed", *campaign.criteria, "mass_factor", "buoyancy_factor",
            "fin_lag_factor", "speed_factor", "current_speed_mps"]
    return {k: row[k] for k in keep}
