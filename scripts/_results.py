"""A results page of the documentation, written by the script that measured its figures.

``write_results(path, title, command, body)`` writes a Markdown page headed by where the figures
come from: the date (UTC), the commit (``git describe --always --dirty``), the machine (cores, CPU)
and its yardstick, a plain Python loop of 1e7 additions timed in the same process (these machines'
speed drifts by tens of percent within an hour: a figure is read beside the yardstick of its run).
The pages live in ``docs/results/``; ``docs/results/index.md`` includes them.
"""

from __future__ import annotations

import datetime
import os
import platform
import subprocess
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "docs" / "results"


def yardstick_s() -> float:
    """Seconds a plain Python loop of 1e7 additions takes here, now (the best of three)."""
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        total = 0
        for i in range(10_000_000):
            total += i
        best = min(best, time.perf_counter() - start)
    return best


def provenance() -> str:
    """One line: when, which commit, which machine, its yardstick."""
    commit = subprocess.run(["git", "-C", str(REPO), "describe", "--always", "--dirty"], capture_output=True,
                            text=True).stdout.strip() or "(no git)"
    cpu = platform.processor() or "cpu"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    date = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    return (f"Written by the script on {date}, commit `{commit}`, on {os.cpu_count()} cores ({cpu}); "
            f"yardstick: a plain Python loop of 1e7 additions took {yardstick_s():.2f} s.")


def markdown_table(header: list[str], rows: list[list]) -> str:
    """A Markdown table (cells as given, str()'d)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def write_results(path: str | Path, title: str, command: str, body: str) -> Path:
    """The page at ``path`` (a name is put in docs/results/): title, provenance, the command, the body."""
    target = Path(path)
    if not target.is_absolute() and target.parent == Path("."):
        target = RESULTS / target
    target.parent.mkdir(parents=True, exist_ok=True)
    text = f"# {title}\n\n{provenance()} Command: `{command}`.\n\n{body.rstrip()}\n"
    target.write_text(text, encoding="utf-8")
    return target


def goals_table(goals) -> str:
    """A table of (goal, value, bound, met) rows, the misses in bold."""
    rows = []
    for label, value, bound, met in goals:
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        rows.append([label, bound, shown, "met" if met else "**missed**"])
    return markdown_table(["goal", "bound", "measured", ""], rows)


def print_goals(title: str, goals: list[tuple]) -> None:
    """The goals (what, figure, goal, met) as lines: ``met`` or ``MISSED``, the figure and the goal."""
    print(f"\n{title}")
    for what, value, goal, ok in goals:
        print(f"  {'met   ' if ok else 'MISSED'} {what}: {value} (goal {goal})")


def goals_json(path, goals: list[tuple], runs: dict) -> None:
    """Write the goals and every run's figures to ``path`` (JSON)."""
    import json

    Path(path).write_text(json.dumps({"goals": [dict(zip(("what", "value", "goal", "met"), g)) for g in goals],
                                      "runs": runs}, indent=1, default=str) + "\n", encoding="utf-8")

