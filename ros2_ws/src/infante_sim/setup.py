"""Install rules of infante_sim (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "infante_sim"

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
    description="INFANTE AUV plant: 6-DOF nonlinear model (pure Python core) and the simulator node that owns /clock.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["sim_node = infante_sim.sim_node:main"]},
)
