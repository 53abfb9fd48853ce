#!/usr/bin/env python3
"""Write tests/durations.json (what ``make test-fast`` leaves out) from a pytest ``--durations=0`` log.

  make test PYTEST_ARGS=--durations=0 | tee /tmp/test.log
  test_durations.py /tmp/test.log            # each test's setup + call + teardown, summed

Exit 2 when the log has no durations (run pytest with --durations=0).
"""

from __future__ import annotations

import _early  # noqa: F401 - first: a Ctrl-C while the script starts is one line and exit 130

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

from _common import ArgumentParser, output_file_problem  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
LINE = re.compile(r"^\s*([0-9.]+)s (setup|call|teardown)\s+(\S+)\s*$")


def main(argv: list[str] | None = None) -> int:
    parser = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("log", type=Path, help="a pytest log with the --durations=0 table")
    parser.add_argument("--out", type=Path, default=REPO / "tests" / "durations.json")
    args = parser.parse_args(argv)
    problem = output_file_problem(str(args.out), "--out")
    if problem:
        print(f"test_durations.py: {problem}", file=sys.stderr)
        return 2
    try:
        text = args.log.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        print(f"test_durations.py: log {args.log}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    seconds: dict[str, float] = {}
    for line in text.splitlines():
        match = LINE.match(line)
        if match:
            seconds[match.group(3)] = round(seconds.get(match.group(3), 0.0) + float(match.group(1)), 2)
    if not seconds:
        print(f"test_durations.py: no durations in {args.log} (run pytest with --durations=0)", file=sys.stderr)
        return 2
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    doc = {"measured": f"a fresh clone of {commit or 'this tree'}; make test PYTEST_ARGS=--durations=0",
           "limit_s": 5.0, "seconds": dict(sorted(seconds.items()))}
    args.out.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    over = sum(1 for v in seconds.values() if v > 5.0)
    print(f"wrote {args.out}: {len(seconds)} tests, {over} over 5 s (left out of make test-fast), "
          f"{sum(seconds.values()):.0f} s in all")
    return 0


if __name__ == "__main__":
    from _common import exit_with

    exit_with(main)
