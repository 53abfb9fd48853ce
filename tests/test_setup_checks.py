"""scripts/check_prerequisites.sh: what a bare machine lacks, named with its package, before set-up."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SCRIPT = REPO / "scripts" / "check_prerequisites.sh"


def check(path_dirs: list[Path], python: str) -> subprocess.CompletedProcess:
    env = {"PATH": os.pathsep.join(map(str, path_dirs)), "PYTHON": python, "HOME": os.environ.get("HOME", "/")}
    return subprocess.run([shutil.which("bash"), str(SCRIPT)], capture_output=True, text=True, env=env, timeout=60)


def tool_dir(tmp_path: Path, names: list[str]) -> Path:
    """A directory with links to only these tools (a machine that has nothing else)."""
    d = tmp_path / "bin"
    d.mkdir(exist_ok=True)
    for name in names:
        found = shutil.which(name)
        if found:
            (d / name).symlink_to(found)
    return d


def test_this_machine_has_everything():
    done = subprocess.run(["bash", str(SCRIPT)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr


def test_a_bare_machine_is_told_each_package(tmp_path):
    bins = tool_dir(tmp_path, ["python3", "dirname", "cat"])  # no compiler, no make
    done = check([bins], "python3")
    assert done.returncode == 1
    lines = done.stderr.strip().splitlines()
    for what, debian in (("C compiler", "gcc"), ("C++ compiler", "g++"), ("make", "make")):
        named = [line for line in lines if what in line and f"apt-get install {debian}" in line]
        assert named and "dnf install" in named[0], lines


def test_an_unsupported_python_and_missing_headers_are_named(tmp_path):
    fake = tmp_path / "python3.9"
    fake.write_text("#!/bin/sh\ncase \"$2\" in\n  *version_info*) echo 3.9 ;;\n  *get_paths*) echo /nowhere ;;\n"
                    "  *) exit 0 ;;\nesac\n")
    fake.chmod(0o755)
    bins = tool_dir(tmp_path, ["cc", "gcc", "c++", "g++", "make"])
    done = check([bins, Path("/usr/bin"), Path("/bin")], str(fake))
    assert done.returncode == 1
    assert "Python 3.9" in done.stderr and "3.11 to 3.13" in done.stderr
    assert "python3-dev" in done.stderr and "python3-devel" in done.stderr
