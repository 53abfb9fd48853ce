"""The gain-scheduled controller bank at run time: load, check, interpolate (numpy only).

The bank is the JSON document written by :mod:`infante_control.design.bank_design` (the
offline LMI synthesis). Nothing here imports the design toolchain (cvxpy, Clarabel): a
node that flies the bank never loads it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
from infante_core.errors import InfanteError

from infante_sim.params import InfanteParameters

#: The bank document's format; a bank of another format is refused.
BANK_FORMAT_VERSION = 2
#: The bank shipped with the package (the source tree's copy when it exists).
BANK_FILE = Path(__file__).resolve().parents[2] / "config" / "gs_bank.json"


def interpolate_gain(points: list[dict], speed: float, key: str = "K"):
    """The gain (or another entry ``key``) at a speed: linear between the two nearest designs, held beyond the ends.

    Parameters
    ----------
    points : list of dict
        Point designs sorted by ``speed`` [m/s], each with its gain ``K`` (a nested list).
    speed : float
        The scheduling speed through the water [m/s].
    key : str
        The entry interpolated: ``"K"`` (default), or a scalar one such as ``"filter_rad_s"``.

    Returns
    -------
    ndarray or float
        The interpolated gain, of the points' shape (a float for a scalar entry).

    Examples
    --------
    >>> points = [{"speed": 1.0, "K": [[1.0, 0.0]]}, {"speed": 2.0, "K": [[3.0, -1.0]]}]
    >>> interpolate_gain(points, 1.25).tolist()
    [[1.5, -0.25]]
    >>> interpolate_gain(points, 2.7).tolist()
    [[3.0, -1.0]]
    >>> filters = [{"speed": 1.0, "filter_rad_s": 1.0}, {"speed": 2.0, "filter_rad_s": 2.0}]
    >>> interpolate_gain(filters, 1.5, "filter_rad_s")
    1.5
    """
    speeds = [p["speed"] for p in points]
    if speed <= speeds[0]:
        value = np.array(points[0][key])
    elif speed >= speeds[-1]:
        value = np.array(points[-1][key])
    else:
        j = int(np.searchsorted(speeds, speed)) - 1
        a = (speed - speeds[j]) / (speeds[j + 1] - speeds[j])
        value = (1 - a) * np.array(points[j][key]) + a * np.array(points[j + 1][key])
    return float(value) if value.ndim == 0 else value


def bank_hash(bank: dict) -> str:
    """A short hash of what the bank flies: plant hash, design speeds and gains (to 6 decimals)."""
    core = {k: bank[k] for k in ("plant_hash", "speeds")}
    core["gains"] = {name: [np.round(np.array(p["K"]), 6).tolist() for p in loop["points"]]
                     for name, loop in bank["loops"].items()}
    return hashlib.sha256(json.dumps(core, sort_keys=True).encode()).hexdigest()[:16]


class BankError(InfanteError, ValueError):
    """A controller bank that cannot be used; the message says why (and names both hashes)."""


def load_bank(path: Path | None = None, params: InfanteParameters | None = None) -> dict:
    """Load a bank; with ``params``, refuse one designed for another plant."""
    path = Path(path) if path else _bank_file()
    try:
        bank = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise BankError(f"controller bank {path} cannot be read: {exc}") from exc
    if not isinstance(bank, dict):
        raise BankError(f"controller bank {path} is not a JSON object")
    if bank.get("format_version") != BANK_FORMAT_VERSION:
        raise BankError(f"bank {path} has format_version {bank.get('format_version')!r}, "
                        f"this code reads {BANK_FORMAT_VERSION}")
    if params is not None and bank.get("plant_hash") != params.hash():
        raise BankError(f"bank {path} was designed for plant hash {bank.get('plant_hash')}, but the running plant "
                        f"has hash {params.hash()}; rerun scripts/design_gs.py")
    for name in ("vertical", "heading"):
        if name not in bank.get("loops", {}):
            raise BankError(f"bank {path} has no '{name}' loop")
    return bank


def _bank_file() -> Path:
    if BANK_FILE.is_file():
        return BANK_FILE
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("infante_control")) / "config" / "gs_bank.json"
