"""The Examples of the packages' docstrings, run (numpy style: they must stay true).

Every module of the workspace's Python packages whose docstrings hold an Example (a ``>>>`` line)
is found and run; a module is not left out by forgetting to list it.
"""

from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "ros2_ws" / "src"
PACKAGES = ("infante_core", "infante_ros", "infante_sim", "infante_control", "infante_bag", "infante_nav",
            "infante_missions")


def _modules_with_examples() -> list[str]:
    names = []
    for package in PACKAGES:
        root = SRC / package
        for path in sorted((root / package).rglob("*.py")):
            if ">>>" in path.read_text(encoding="utf-8"):
                names.append(".".join(path.relative_to(root).with_suffix("").parts))
    return names


MODULES = _modules_with_examples()


def test_the_modules_with_examples_are_found():
    """The search finds the modules known to carry Examples (a search that found nothing would pass)."""
    assert {"infante_core.frames", "infante_control.mpc.step_kernels", "infante_core.errors",
            "infante_nav.consistency", "infante_sim.envelope", "infante_sim.vehicle_mesh",
            "infante_missions.verdict", "infante_nav.ekf"} <= set(MODULES), MODULES


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    """Every Example of the module runs (one that doctest cannot reach, in a compiled function's docstring
    say, would be counted here and missed) and holds."""
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    written = sum(1 for line in Path(module.__file__).read_text(encoding="utf-8").splitlines()
                  if line.lstrip().startswith(">>> "))
    assert result.attempted == written, f"{name}: {written} examples written, {result.attempted} run"
    assert result.failed == 0
