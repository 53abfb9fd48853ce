"""INFANTE plant parameters: loading, validation, provenance and a stable hash.

The parameter file (``config/infante_params.yaml``) holds dimensional coefficients in SI
units, each with a unit and a source (see the file's header). This module never imports
rclpy.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import yaml
from infante_core.errors import InfanteError

DEFAULT_PARAMS_FILE = Path(__file__).resolve().parent.parent / "config" / "infante_params.yaml"
SOURCES = ("seed_table2", "seed_AB", "axisymmetry", "assumption")


def config_file(name: str) -> Path:
    """One of the package's config files: beside the source tree, else in the installed share directory."""
    beside = DEFAULT_PARAMS_FILE.parent / name
    if beside.is_file():
        return beside
    try:  # installed without the source tree (a non-symlink colcon install, a copy of the package)
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory("infante_sim")) / "config" / name
    except Exception as exc:  # pragma: no cover - only without the source tree
        raise FileNotFoundError(f"cannot find {name} ({exc})") from exc


def _find_default_file() -> Path:
    """The parameter file (see :func:`config_file`)."""
    return config_file(DEFAULT_PARAMS_FILE.name)


class ParameterError(InfanteError, ValueError):
    """A parameter set is malformed; the message names the field and the value."""


@dataclasses.dataclass(frozen=True)
class InfanteParameters:
    """Dimensional coefficients of the INFANTE 6-DOF model (SI units, body FRD, CG origin).

    Force terms follow the seed's eqs. (10)-(15): e.g. heave ``Z = Z_uw*u*w + Z_uq*u*q +
    Z_ww*w*``|w|`` + Z_qq*q*``|q|`` + Z_ds*u**2*delta_s + Z_db*u**2*delta_b`` plus restoring forces.
    Added-mass terms (``*_dot``) sit in the mass matrix.
    """

    mass: float
    inertia_x: float
    inertia_y: float
    inertia_z: float
    gravity: float
    buoyancy_ratio: float
    bg_distance: float
    X_udot: float
    X_uu: float
    X_wq: float
    X_qq: float
    X_rr: float
    X_vv: float
    X_ww: float
    X_w_ds: float
    X_q_ds: float
    X_dsds: float
    X_dbdb: float
    X_drdr: float
    Z_wdot: float
    Z_qdot: float
    M_wdot: float
    M_qdot: float
    Z_uw: float
    Z_uq: float
    M_uw: float
    M_uq: float
    Z_ww: float
    M_ww: float
    Z_qq: float
    M_qq: float
    Z_ds: float
    M_ds: float
    Z_db: float
    M_db: float
    Y_vdot: float
    Y_rdot: float
    N_vdot: float
    N_rdot: float
    Y_vv: float
    N_vv: float
    Y_rr: float
    N_rr: float
    Y_uv: float
    Y_ur: float
    N_uv: float
    N_ur: float
    Y_dr: float
    N_dr: float
    K_pdot: float
    K_p: float
    K_pp: float
    fin_limit: float
    fin_rate_limit: float
    fin_time_constant: float
    thrust_min: float
    thrust_max: float
    thrust_time_constant: float
    depth_rating: float

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
                raise ParameterError(f"parameter '{field.name}' must be a finite number, got {value!r}")
        positive = ("mass", "inertia_x", "inertia_y", "inertia_z", "gravity", "buoyancy_ratio",
                    "fin_limit", "fin_rate_limit", "fin_time_constant", "thrust_time_constant",
                    "thrust_max", "depth_rating")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"parameter '{name}' must be > 0, got {getattr(self, name)!r}")
        if self.bg_distance < 0.0:
            raise ParameterError(f"parameter 'bg_distance' must be >= 0 (CB above CG), got {self.bg_distance!r}")
        if self.thrust_min >= self.thrust_max:
            raise ParameterError(
                f"parameter 'thrust_min' ({self.thrust_min!r}) must be below 'thrust_max' ({self.thrust_max!r})")
        if self.mass - self.Z_wdot <= 0 or self.inertia_y - self.M_qdot <= 0:
            raise ParameterError("mass matrix is not positive: check 'mass', 'Z_wdot', 'inertia_y', 'M_qdot'")

    # ------------------------------------------------------------------ derived quantities
    @property
    def weight(self) -> float:
        """W = m g [N]."""
        return self.mass * self.gravity

    @property
    def buoyancy(self) -> float:
        """B [N]."""
        return self.weight * self.buoyancy_ratio

    def as_dict(self) -> dict[str, float]:
        """Every coefficient by name (SI units)."""
        return dataclasses.asdict(self)

    def replace(self, **changes: float) -> InfanteParameters:
        """A copy with some coefficients changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def hash(self) -> str:
        """SHA-256 (hex, first 16 chars) of the canonical JSON of every coefficient.

        A controller bank records the hash of the plant it was designed on; a node refuses a
        bank whose hash differs from the running plant's.
        """
        canonical = json.dumps({k: float(repr_round(v)) for k, v in self.as_dict().items()}, sort_keys=True)
        return hashlib.sha256(canonical.encode()).hexdigest()[:16]


def repr_round(value: float) -> float:
    """Round to 12 significant digits so that the hash ignores float noise."""
    return float(f"{value:.12g}")


def load_parameters(path: str | Path | None = None) -> InfanteParameters:
    """Load and validate a parameter file (see ``config/infante_params.yaml``).

    Raises ParameterError naming the field for a missing, unknown or malformed entry.
    """
    path = Path(path) if path is not None else _find_default_file()
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ParameterError(f"plant parameter file {path} cannot be read: {' '.join(str(exc).split())}") from exc
    return parameters_from_document(document, origin=str(path))


def parameters_from_document(document: Any, origin: str = "<document>") -> InfanteParameters:
    """Parameters from a parsed YAML document; raises ParameterError naming the field."""
    if not isinstance(document, dict) or not isinstance(document.get("parameters"), dict):
        raise ParameterError(f"{origin}: expected a mapping with a 'parameters' mapping")
    entries = document["parameters"]
    names = {f.name for f in dataclasses.fields(InfanteParameters)}
    unknown = sorted(set(entries) - names)
    if unknown:
        raise ParameterError(f"{origin}: unknown parameter(s) {unknown}")
    missing = sorted(names - set(entries))
    if missing:
        raise ParameterError(f"{origin}: missing parameter(s) {missing}")
    values = {}
    for name, entry in entries.items():
        if not isinstance(entry, dict) or "value" not in entry:
            raise ParameterError(f"{origin}: parameter '{name}' must be a mapping with 'value', got {entry!r}")
        source = entry.get("source")
        if source not in SOURCES:
            raise ParameterError(f"{origin}: parameter '{name}' has source {source!r}, expected one of {SOURCES}")
        values[name] = entry["value"]
    return InfanteParameters(**values)


def provenance(path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """Every entry of the parameter file with its unit and source (for reports)."""
    path = Path(path) if path is not None else _find_default_file()
    with open(path, encoding="utf-8") as stream:
        return yaml.safe_load(stream)["parameters"]


def write_parameters(params: InfanteParameters, path: str | Path, note: str = "") -> Path:
    """Write a parameter file in the package's format.

    Units and sources are kept from the default file; ``note`` goes into the header (e.g. a
    perturbed plant for a Monte Carlo spot check).
    """
    base = provenance()
    document = {"schema_version": 1, "name": f"INFANTE {note}".strip(),
                "parameters": {name: {"value": float(value), "unit": base[name]["unit"],
                                      "source": base[name]["source"]}
                               for name, value in params.as_dict().items()}}
    path = Path(path)
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return path
