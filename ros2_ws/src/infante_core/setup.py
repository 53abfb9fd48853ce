"""Install rules of infante_core (ament_python; a plain setuptools package without ROS too)."""
from setuptools import find_packages, setup

PACKAGE = "infante_core"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="INFANTE stack developers",
    maintainer_email="infante-dev@example.com",
    description="The INFANTE stack's ROS-free core types: errors, samples, frames, stamps, ranges.",
    license="Apache-2.0",
)
