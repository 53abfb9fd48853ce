"""Install rules of infante_ros (ament_python)."""
from setuptools import find_packages, setup

PACKAGE = "infante_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["fastdds_localhost.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="INFANTE stack developers",
    maintainer_email="infante-dev@example.com",
    description="Shared ROS helpers of the INFANTE stack: frames, typed samples, topics, QoS, conversions, "
                "parameters, spin.",
    license="Apache-2.0",
)
