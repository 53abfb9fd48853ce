"""YAML loading for the stack's configuration files (pure): numbers as a user writes them.

PyYAML follows YAML 1.1, in which ``1e12`` (no dot) is a string; a user who writes it means a
number. :func:`load_yaml` reads it as one (YAML 1.2's float rule), and everything else as
``yaml.safe_load`` does.
"""

from __future__ import annotations

import re
from typing import Any

import yaml


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e12``, ``-2E-3`` and ``5e+3`` as floats."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def load_yaml(text: str) -> Any:
    """Parse one YAML document.

    Examples
    --------
    >>> load_yaml("{a: 1e12, b: 2.5, c: abc, d: -2E-3}")
    {'a': 1000000000000.0, 'b': 2.5, 'c': 'abc', 'd': -0.002}
    """
    return yaml.load(text, Loader=_Loader)  # a SafeLoader subclass
