"""Install rules of infante_bag (ament_python)."""
from setuptools import find_packages, setup

PACKAGE = "infante_bag"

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
    description="rosbag2-compatible MCAP recording (pure writer core), the recorder node, and bag recovery.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["recorder_node = infante_bag.recorder_node:main"]},
)
