"""Every test that touches ROS stays on this machine and on a domain of its own.

The numba kernels are compiled (and cached on disk) once, before any test starts node
processes: on a fresh clone three node processes would otherwise compile them
concurrently at their first step, and a lock-step test would wait on that.
"""

import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))


def pytest_sessionstart(session):
    from pathlib import Path

    from hysteresis_control import build
    from hysteresis_control.params import node_parameters

    for config in sorted((Path(__file__).parents[1] / "config").glob("*.yaml")):
        build.build_loop(node_parameters(config)).run(steps=10)
