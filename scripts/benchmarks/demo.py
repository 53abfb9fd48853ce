"""make demo's command, timed from outside."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from benchmarks.common import SCRIPTS


def bench_demo() -> dict:
    """make demo's command, timed from outside, and its own timing.json."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, str(SCRIPTS / "run_mission.py"), "--scenario",
                               "circle_depth", "--controller", "both", "--out", tmp], capture_output=True, text=True,
                              timeout=3600)
        wall = time.perf_counter() - start
        if done.returncode != 0:
            raise RuntimeError(f"the demo exited {done.returncode}: {done.stderr[-2000:]}")
        timing = json.loads(next(Path(tmp).glob("*/timing.json")).read_text(encoding="utf-8"))
    stacks = sum(timing["stack_wall_s"].values())
    return {"demo_wall_s": round(wall, 1), "demo_stacks_wall_s": round(stacks, 1),
            "demo_report_wall_s": timing["report_wall_s"], "demo_report_share": timing["report_share"],
            "demo_wall_over_stacks": round(wall / stacks, 3)}
