"""Install rules of infante_missions (ament_python)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "infante_missions"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config/scenarios", glob("config/scenarios/*.yaml")),
        ("share/" + PACKAGE + "/config/campaigns", glob("config/campaigns/*.yaml")),
        ("share/" + PACKAGE + "/config/fleets", glob("config/fleets/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="INFANTE stack developers",
    maintainer_email="infante-dev@example.com",
    description="INFANTE missions: scenarios, the stack runner, closed-loop runs, metrics, reports, Monte Carlo.",
    license="Apache-2.0",
)
