"""A node's status file: its run's state and counts as JSON, for a process-per-node run to read (no rclpy).

A node started as its own process has no other way to hand its counts to the run that started
it than its exit code and its log. With ``status_file:=PATH`` the simulator, the controllers and
the estimator keep a JSON document there (the simulator every second of wall time, every node at
its end), written to a temporary file and renamed over the old one, so a reader never sees half
of one. :func:`read_status_file` is the reader's side.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path


def write_status_file(path: str | os.PathLike, status: dict, logger=None, owner=None) -> bool:
    """``status`` as JSON at ``path`` (atomically); False, said once through ``logger``, when it cannot be written.

    ``owner``, when given, gets ``_status_failed = True`` on a failure (the node stops trying).
    """
    target = Path(path)
    tmp = target.with_name(target.name + ".tmp")
    try:
        tmp.write_text(json.dumps(_json_ready(status), indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, target)
        return True
    except OSError as exc:
        if logger is not None:
            logger.error(f"cannot write the status file {target}: {exc.strerror or exc}; the run's counts are "
                         "in this log only")
        if owner is not None:
            owner._status_failed = True
        return False


def read_status_file(path: str | os.PathLike) -> dict:
    """The status a node last wrote at ``path``; {} when there is none (yet) or it cannot be read."""
    try:
        document = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return document if isinstance(document, dict) else {}


def _json_ready(value):
    """NaN and infinities as None (JSON has neither); containers walked."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(v) for v in value]
    return value
