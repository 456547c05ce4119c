"""ament_python package: ``colcon build`` installs executables to lib/hysteresis_control
(setup.cfg) so ``ros2 run hysteresis_control <node>`` finds them; ``pip install .`` (or
``-e .``) puts the same entry points on a virtualenv's PATH and installs the runtime
dependencies of requirements.txt (package.xml declares the same ones for rosdep;
test/test_packaging.py checks that the two agree)."""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "hysteresis_control"


def requirements(path: str = "requirements.txt") -> list[str]:
    """The requirement lines of a pip requirements file (no comments, options or includes)."""
    lines = (line.split("#", 1)[0].strip() for line in (Path(__file__).parent / path).open())
    return [line for line in lines if line and not line.startswith("-")]


NODES = {
    "actuator_plant": "hysteresis_control.nodes.actuator_plant:main",
    "drnn_compensator": "hysteresis_control.nodes.drnn_compensator:main",
    "drnn_identifier": "hysteresis_control.nodes.drnn_identifier:main",
    "gnnc_controller": "hysteresis_control.nodes.gnnc_controller:main",
    "composed_loop": "hysteresis_control.nodes.composed:main",
    "bag_recorder": "hysteresis_control.nodes.bag_recorder:main",
    "bag_player": "hysteresis_control.nodes.bag_player:main",
    "live_view": "hysteresis_control.nodes.live_view:main",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/foxglove", glob("config/foxglove/*.json")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=requirements(),
    python_requires=">=3.10",
    zip_safe=True,
    maintainer="hysteresis_control maintainers",
    description="DRNN hysteresis compensation and GNNC control as ROS 2 nodes",
    license="Apache-2.0",
        entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in NODES.items()]
        + ["hysteresis-control = hysteresis_control.cli:main"],
    },
)
