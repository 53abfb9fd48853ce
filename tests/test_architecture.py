"""The house: who may import whom, what each package.xml declares, no cycles, design apart."""

from __future__ import annotations

import subprocess
import sys

import architecture as arch
import pytest

#: The floors, bottom up: each package may import only from the ones listed for it.
FLOORS = {
    "infante_core": set(),
    "infante_ros": {"infante_core", "infante_msgs"},
    "infante_sim": {"infante_core", "infante_msgs", "infante_ros"},
    "infante_control": {"infante_core", "infante_msgs", "infante_ros", "infante_sim"},
    "infante_bag": {"infante_core", "infante_msgs", "infante_ros"},
    "infante_nav": {"infante_core", "infante_msgs", "infante_ros", "infante_sim"},
    "infante_missions": {"infante_core", "infante_msgs", "infante_ros", "infante_sim", "infante_control",
                         "infante_bag", "infante_nav"},
}
#: Modules that talk to ROS (rclpy or message types); every other module is pure core.
ROS_MODULES = ("infante_ros.conversions", "infante_ros.cdr_templates", "infante_ros.cdr_inputs",
               "infante_ros.instant_messages", "infante_ros.qos", "infante_ros.parameters", "infante_ros.spin",
               "infante_ros.publisher_guard",
               "infante_bag.live_view",
               "infante_ros.discovery", "infante_sim.sim_node", "infante_control.nodes.", "infante_bag.recorder_node",
               "infante_missions.stack", "infante_missions.fleet_stack", "infante_nav.nav_node")
ROS_IMPORTS = ("rclpy", "rcl_interfaces", "nav_msgs", "std_msgs", "geometry_msgs", "rosgraph_msgs",
               "builtin_interfaces", "infante_msgs", "std_srvs", "visualization_msgs", "tf2_msgs", "sensor_msgs")
DESIGN_TOOLS = ("cvxpy", "clarabel", "control", "slycot")


@pytest.mark.parametrize("package", sorted(arch.python_packages()))
def test_package_xml_declares_exactly_what_the_code_imports(package):
    required, declared = arch.required_keys(package), arch.declared_keys(package)
    assert not [k for k in required if k.startswith("<unmapped")], required
    assert declared == required, (f"{package}/package.xml: missing {sorted(required - declared)}, "
                                  f"not imported {sorted(declared - required)}")


def test_no_import_cycles():
    assert arch.find_cycle(arch.module_graph()) is None
    assert arch.find_cycle(arch.package_graph()) is None


def test_packages_import_only_from_the_floors_below():
    for package, uses in arch.package_graph().items():
        assert uses <= FLOORS[package], f"{package} imports {sorted(uses - FLOORS[package])}"


def _all_imports() -> dict[str, set[str]]:
    out = {}
    for package_dir in arch.python_packages().values():
        for path in package_dir.rglob("*.py"):
            module = arch.module_name(path, package_dir)
            out[module] = arch.imports_of(path, module)
    return out


def test_only_the_design_subpackage_imports_the_lmi_toolchain():
    for module, names in _all_imports().items():
        tops = {n.split(".")[0] for n in names}
        if not module.startswith("infante_control.design"):
            assert not tops & set(DESIGN_TOOLS), f"{module} imports {sorted(tops & set(DESIGN_TOOLS))}"
            assert not any(n.startswith("infante_control.design") for n in names), f"{module} imports the design"


def test_the_core_is_pure_and_nothing_below_imports_the_nodes():
    for module, names in _all_imports().items():
        tops = {n.split(".")[0] for n in names}
        if not module.startswith(ROS_MODULES):
            assert not tops & set(ROS_IMPORTS), f"pure module {module} imports {sorted(tops & set(ROS_IMPORTS))}"
        if not module.startswith(("infante_control.nodes", "infante_missions")):
            assert not any(n.startswith("infante_control.nodes") for n in names), f"{module} imports a node"


def test_the_node_processes_never_load_the_design_toolchain():
    """Import every node and build both autopilots (the GS one loads and checks its bank)."""
    code = (
        "import sys\n"
        "import infante_control.nodes.gs_node, infante_control.nodes.mpc_node, infante_control.nodes.guidance_node\n"
        "import infante_sim.sim_node, infante_bag.recorder_node\n"
        "from infante_control.scheduled.autopilot import GsAutopilot\n"
        "from infante_control.mpc.autopilot import MpcAutopilot, load_preset\n"
        "from infante_sim.params import load_parameters\n"
        "p = load_parameters(); GsAutopilot(p); MpcAutopilot(p, load_preset('tuned'))\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('cvxpy', 'clarabel')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_the_pure_cores_run_without_ros():
    """With rclpy, infante_ros and every message package made unimportable, the simulator, the sensors, both
    autopilots, guidance and the pure-core closed loop import and fly 20 s: they need only infante_core."""
    blocked = ("rclpy", "infante_ros", "infante_msgs") + ROS_IMPORTS
    code = (
        "import sys, importlib.abc\n"
        f"BLOCKED = {blocked!r}\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in BLOCKED:\n"
        "            raise ImportError(f'{name} is blocked: the pure core must not need it')\n"
        "        return None\n"
        "sys.meta_path.insert(0, Block())\n"
        "from infante_sim.simulator import Simulator\n"
        "import infante_sim.sensors\n"
        "from infante_sim.params import load_parameters\n"
        "from infante_control.scheduled.autopilot import GsAutopilot\n"
        "from infante_control.mpc.autopilot import MpcAutopilot, load_preset\n"
        "from infante_control.guidance.core import DepthProfile, Guidance, SpeedProfile\n"
        "from infante_missions.closed_loop import run\n"
        "p = load_parameters()\n"
        "for ap in (GsAutopilot(p), MpcAutopilot(p, load_preset('tuned'))):\n"
        "    g = Guidance(DepthProfile('step', depth_m=10.0, final_m=12.0, start_s=1.0), SpeedProfile(2.0))\n"
        "    out = run(Simulator(p, dt=0.01, initial_depth=10.0), ap, g, 20.0)\n"
        "    assert out['metrics']['duration_s'] > 19.0\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & set(BLOCKED)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]", out.stdout
