"""Helpers shared by the scripts: domain and discovery defaults, safe output paths."""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable
from pathlib import Path

from infante_core.errors import InputError

REPO = Path(__file__).resolve().parent.parent


def configure_ros_environment(domain_id: int | None) -> None:
    """Localhost-only discovery by default; a chosen ROS_DOMAIN_ID (0..101) if given."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if domain_id is not None:
        if not 0 <= domain_id <= 101:
            raise SystemExit(f"--domain-id must be within 0..101, got {domain_id}")
        os.environ["ROS_DOMAIN_ID"] = str(domain_id)


_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,99}$")


def safe_child(base: Path, name: str) -> Path:
    """``base / name`` for a plain name only: no separators, no '..', nothing outside ``base``."""
    if not _SAFE_NAME.match(name) or ".." in name:
        raise InputError(f"name {name!r} is not a plain file name (letters, digits, '_', '-', '.')")
    path = (base / name).resolve()
    if base.resolve() not in path.parents:
        raise InputError(f"name {name!r} escapes the output directory {base}")
    return path


def output_file_problem(value: str | None, flag: str) -> str:
    """Why ``value`` cannot be written as an output file ("" when it can), checked before any work.

    Refuses an empty name, a directory, a parent that is missing or not a directory, and a
    parent this user cannot write into; the answer names the flag and the value.
    """
    if value is None:
        return ""
    if not value.strip():
        return f"{flag} '': give a file name"
    path = Path(value)
    if path.is_dir():
        return f"{flag} {value}: is a directory; give a file name"
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        return f"{flag} {value}: its directory {parent} does not exist"
    if not os.access(parent, os.W_OK):
        return f"{flag} {value}: its directory {parent} is not writable"
    if path.exists() and not os.access(path, os.W_OK):
        return f"{flag} {value}: the file exists and is not writable"
    return ""


def output_dir_problem(value: str | None, flag: str) -> str:
    """Why ``value`` cannot be an output directory ("" when it can): empty, a file, or unwritable."""
    if value is None:
        return ""
    if not value.strip():
        return f"{flag} '': give a directory"
    path = Path(value)
    if path.exists() and not path.is_dir():
        return f"{flag} {value}: is a file, not a directory"
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK):
        return f"{flag} {value}: {probe} is not a writable directory"
    return ""


def exit_with(main: Callable[[], int]) -> None:
    """``sys.exit(main())``, with a Ctrl-C that ``main`` does not handle as one line and exit 130, not a traceback."""
    try:
        code = main()
    except KeyboardInterrupt:
        print(f"{Path(sys.argv[0]).name}: interrupted", file=sys.stderr)
        code = 130
    sys.exit(code)
