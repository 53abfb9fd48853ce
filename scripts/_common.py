"""Helpers shared by the scripts: domain and discovery defaults, safe output paths."""

from __future__ import annotations

import os
import re
from pathlib import Path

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
        raise ValueError(f"name {name!r} is not a plain file name (letters, digits, '_', '-', '.')")
    path = (base / name).resolve()
    if base.resolve() not in path.parents:
        raise ValueError(f"name {name!r} escapes the output directory {base}")
    return path
