"""Install rules of infante_control (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "infante_control"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", [f for f in glob("config/*") if "." in f.rsplit("/", 1)[-1]]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="INFANTE stack developers",
    maintainer_email="infante-dev@example.com",
    description="INFANTE AUV controllers (MPC, gain-scheduled H-infinity) and guidance: pure cores and thin nodes.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "mpc_node = infante_control.nodes.mpc_node:main",
        "gs_node = infante_control.nodes.gs_node:main",
        "guidance_node = infante_control.nodes.guidance_node:main",
        "open_loop_node = infante_control.nodes.open_loop_node:main",
    ]},
)
