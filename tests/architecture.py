"""What the workspace's Python code imports, read with ``ast`` (no code is run).

Used by ``test_architecture.py`` to check that every ``package.xml`` declares exactly what its
code imports, that there are no import cycles, and that the design toolchain stays in
``infante_control.design``.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SRC = REPO / "ros2_ws" / "src"

#: Python import name -> the dependency key a package.xml names for it. ROS packages are
#: named as themselves; third-party Python libraries by their rosdep key (pinned in
#: requirements.lock when the stack runs from PyPI wheels).
PYTHON_KEYS = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "yaml": "python3-yaml", "osqp": "python3-osqp-pip",
    "daqp": "python3-daqp-pip",
    "cvxpy": "python3-cvxpy-pip", "clarabel": "python3-clarabel-pip", "mcap": "python3-mcap-pip",
    "mcap_ros2": "python3-mcap-ros2-support-pip", "matplotlib": "python3-matplotlib",
    "control": "python3-control-pip", "slycot": "python3-slycot-pip", "tqdm": "python3-tqdm",
    "dask": "python3-dask-pip", "distributed": "python3-distributed-pip", "pyarrow": "python3-pyarrow-pip",
    "foxglove": "python3-foxglove-sdk-pip", "numba": "python3-numba", "rosbags": "python3-rosbags-pip",
    "plotly": "python3-plotly", "rasterio": "python3-rasterio",
}
ROS_PACKAGES = {"rclpy", "nav_msgs", "std_msgs", "std_srvs", "geometry_msgs", "rosgraph_msgs", "builtin_interfaces",
                "rcl_interfaces", "ament_index_python", "rosidl_runtime_py", "visualization_msgs", "tf2_msgs",
                "sensor_msgs"}


def python_packages() -> dict[str, Path]:
    """Every ament_python package of the workspace: name -> its Python package directory."""
    out = {}
    for manifest in sorted(SRC.glob("*/package.xml")):
        name = manifest.parent.name
        if (manifest.parent / name / "__init__.py").is_file():
            out[name] = manifest.parent / name
    return out


def module_name(path: Path, package_dir: Path) -> str:
    """``infante_control/mpc/autopilot.py`` -> ``infante_control.mpc.autopilot``."""
    rel = path.relative_to(package_dir.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_of(path: Path, module: str) -> set[str]:
    """The absolute module names one file imports (anywhere in the file, relative ones resolved)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[:len(base) - node.level + (1 if is_package else 0)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            out.add(prefix)
            # "from pkg import submodule" imports the submodule too
            out.update(f"{prefix}.{alias.name}" for alias in node.names)
    return out


def module_graph() -> dict[str, set[str]]:
    """Every workspace module -> the workspace modules it imports."""
    files = {}
    for package_dir in python_packages().values():
        for path in sorted(package_dir.rglob("*.py")):
            files[module_name(path, package_dir)] = path
    graph = {}
    for module, path in files.items():
        graph[module] = {name for name in imports_of(path, module) if name in files and name != module}
    return graph


def external_imports(package: str) -> set[str]:
    """Top-level names of everything a package's code imports from outside itself (stdlib left out)."""
    package_dir = python_packages()[package]
    names: set[str] = set()
    for path in package_dir.rglob("*.py"):
        for name in imports_of(path, module_name(path, package_dir)):
            top = name.split(".")[0]
            if top and top != package and top not in sys.stdlib_module_names and top != "__future__":
                names.add(top)
    return names


def required_keys(package: str) -> set[str]:
    """The package.xml dependency keys the code's imports call for."""
    keys = set()
    for top in external_imports(package):
        if top.startswith("infante_") or top in ROS_PACKAGES:
            keys.add(top)
        elif top in PYTHON_KEYS:
            keys.add(PYTHON_KEYS[top])
        else:
            keys.add(f"<unmapped import {top}>")
    return keys


def declared_keys(package: str) -> set[str]:
    """What a package.xml declares as run-time dependencies (depend and exec_depend)."""
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend") for e in root.findall(tag)}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules, or None (iterative depth-first search)."""
    colour = dict.fromkeys(graph, 0)
    for start in graph:
        if colour[start]:
            continue
        stack = [(start, iter(sorted(graph[start])))]
        path = [start]
        colour[start] = 1
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                colour[node] = 2
                stack.pop()
                path.pop()
            elif colour.get(child) == 1:
                return path[path.index(child):] + [child]
            elif colour.get(child) == 0:
                colour[child] = 1
                path.append(child)
                stack.append((child, iter(sorted(graph.get(child, ())))))
    return None


def package_graph() -> dict[str, set[str]]:
    """Workspace package -> the workspace packages its code imports."""
    return {p: {t for t in external_imports(p) if t.startswith("infante_")} for p in python_packages()}
