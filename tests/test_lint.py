"""Lint is part of the suite: ruff on the Python, hadolint on the Dockerfile."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_ruff_is_clean():
    result = subprocess.run([shutil.which("ruff") or "ruff", "check", "."], cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_hadolint_is_clean_on_the_dockerfile():
    result = subprocess.run([shutil.which("hadolint") or "hadolint", "Dockerfile"], cwd=REPO,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_dockerfile_uses_the_ci_setup_path():
    """The image runs scripts/setup.sh (what make setup runs) and the Makefile's demo command; the
    lock is installed before the sources are copied; no pip cache; the compiler only in the build
    stage; a non-root user; and .dockerignore keeps host state out."""
    text = (REPO / "Dockerfile").read_text()
    makefile = (REPO / "Makefile").read_text()
    assert "bash scripts/setup.sh" in makefile and "RUN bash scripts/setup.sh" in text
    demo = next(line for line in makefile.splitlines() if "run_mission.py" in line).split(")", 1)[1].strip()
    assert demo.startswith("python scripts/run_mission.py") and demo in text
    order = [text.index(step) for step in ("COPY requirements.lock", "RUN INFANTE_SETUP_STAGE=packages", "COPY . .")]
    assert order == sorted(order)
    assert "PIP_NO_CACHE_DIR=1" in text and text.count("FROM ") == 2
    final = text[text.rindex("FROM "):]
    assert "g++" not in final and "USER 1000" in final
    ignored = set((REPO / ".dockerignore").read_text().split())
    assert {".venv", "ros2_ws/build", "ros2_ws/install", ".git", ".hypothesis", ".ruff_cache", "**/__pycache__",
            "ros2_ws/build.log"} <= ignored
    assert (REPO / ".ci" / "run").read_text().strip().endswith("make test")
