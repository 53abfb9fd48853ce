"""The Monte Carlo campaign on 1 and 2 dask workers, and the reference plant."""

from __future__ import annotations

import time
from pathlib import Path


def _noop(i: int) -> int:
    return i


def bench_campaign(runs: int = 200) -> dict:
    import dataclasses
    import os
    import tempfile

    from infante_missions.campaign import load_campaign
    from infante_missions.campaign_engine import close, open_client, run_campaign, warm_up

    campaign = load_campaign("default")
    campaign = dataclasses.replace(campaign, runs=runs // len(campaign.controllers))
    out: dict = {"campaign_runs": len(campaign.run_keys())}
    for workers, plant in ((1, "compiled"), (2, "compiled"), (2, "python")):
        before = os.environ.get("INFANTE_PLANT")
        os.environ["INFANTE_PLANT"] = plant  # the workers are started now and inherit it
        try:
            client, owned = open_client(None, workers)
        finally:
            os.environ.pop("INFANTE_PLANT") if before is None else os.environ.__setitem__("INFANTE_PLANT", before)
        if plant == "python":
            try:
                warm_up(client)
                with tempfile.TemporaryDirectory() as tmp:
                    outcome = run_campaign(campaign, Path(tmp), client, progress=False)
            finally:
                close(client, owned)
            out["campaign_runs_per_s_2_reference"] = round(outcome.ran / outcome.elapsed_s, 3)
            continue
        try:
            warm_up(client)
            with tempfile.TemporaryDirectory() as tmp:
                outcome = run_campaign(campaign, Path(tmp), client, progress=False)
            if workers == 2:
                start = time.perf_counter()
                client.gather(client.map(_noop, range(500), pure=False))
                out["campaign_noop_task_ms"] = round(1000 * (time.perf_counter() - start) / 500, 3)
        finally:
            close(client, owned)
        busy = sum(outcome.table.column("wall_s").to_pylist())
        out[f"campaign_runs_per_s_{workers}"] = round(outcome.ran / outcome.elapsed_s, 3)
        out[f"campaign_elapsed_s_{workers}"] = round(outcome.elapsed_s, 1)
        out[f"campaign_overhead_ms_per_run_{workers}"] = round(
            1000 * (outcome.elapsed_s * workers - busy) / outcome.ran, 1)
    out["campaign_speedup_2_over_1"] = round(out["campaign_runs_per_s_2"] / out["campaign_runs_per_s_1"], 3)
    out["campaign_10000_runs_h"] = round(10000 / out["campaign_runs_per_s_2"] / 3600, 3)
    out["campaign_speedup_vs_reference"] = round(out["campaign_runs_per_s_2"] / out["campaign_runs_per_s_2_reference"],
                                                 2)
    return out
