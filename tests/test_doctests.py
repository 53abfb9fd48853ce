"""The Examples of the core's docstrings, run (numpy style: they must stay true)."""

from __future__ import annotations

import doctest
import importlib

import pytest

#: Modules whose docstrings carry Examples; each must have at least one and pass all.
MODULES = ("infante_core.frames", "infante_core.samples", "infante_core.ranges", "infante_core.stamps",
           "infante_sim.model", "infante_sim.linearize", "infante_sim.yaml_io", "infante_control.common.lti",
           "infante_control.common.autopilot", "infante_control.common.sampling", "infante_control.scheduled.bank",
           "infante_missions.report", "infante_missions.monte_carlo", "infante_control.design.bank_design",
           "infante_bag.bag_writer", "infante_control.guidance.paths", "infante_sim.sensors",
           "infante_control.design.lpv", "infante_missions.metrics")


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0, f"{name} has no Examples"
    assert result.failed == 0
