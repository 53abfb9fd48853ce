"""The bag's zstd level: size and compression CPU."""

from __future__ import annotations

import time
from pathlib import Path

from benchmarks.common import child, domain


def _recorded_bag(duration: float, domain_id: int, out: str) -> dict:
    import dataclasses

    from infante_missions.scenario import load_scenario
    from infante_missions.stack import run_in_process

    scenario = dataclasses.replace(load_scenario("circle_depth"), duration_s=duration)
    run_in_process(scenario, "mpc", Path(out), domain_id=domain_id)
    return {"bag": out}


def bench_recorder(duration: float = 120.0) -> dict:
    """The zstd level's price: a stack's bag rewritten at levels 1, 3, 6, 19 (size, compression CPU)."""
    import tempfile

    import mcap.writer

    from infante_bag.bag_writer import recover

    out: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "source"
        child("recorder", f"_recorded_bag({duration}, {domain()}, {str(source)!r})")
        mcap_file = next(source.glob("*.mcap"))
        levelled = mcap.writer.zstandard
        for level in (1, 3, 6, 19):
            cpu = [0.0]
            inner = levelled.compress

            def timed(data, inner=inner, cpu=cpu):
                start = time.process_time()
                try:
                    return inner(data)
                finally:
                    cpu[0] += time.process_time() - start

            levelled.compress = timed
            target = Path(tmp) / f"level{level}"
            try:
                recover(mcap_file, target, zstd_level=level)
            finally:
                del levelled.compress
            size = sum(f.stat().st_size for f in target.glob("*.mcap"))
            out[f"recorder_kb_per_s_zstd{level}"] = round(size / duration / 1000, 2)
            out[f"recorder_compress_ms_per_mission_s_zstd{level}"] = round(1000 * cpu[0] / duration, 3)
    return out
