"""Install rules of infante_nav (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "infante_nav"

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
    description="INFANTE's navigation: an EKF on IMU, DVL, pressure, AHRS and GNSS (pure core) and its node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["nav_node = infante_nav.nav_node:main"]},
)
