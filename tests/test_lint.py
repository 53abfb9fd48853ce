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
    text = (REPO / "Dockerfile").read_text()
    assert "RUN make setup" in text and 'CMD ["make", "demo"]' in text
    assert (REPO / ".ci" / "run").read_text().strip().endswith("make test")
