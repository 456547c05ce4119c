"""Shared fixtures of the bag tests: a small simulated trajectory and its bag."""

from pathlib import Path

import numpy as np
import pytest

from hysteresis_control.bag.writer import write_trajectory
from hysteresis_control.topics import LOOP_TOPICS

STEPS = 2500
TS = 1e-3
METADATA = {
    "mode": "lock-step",
    "config_file": "config/example_7_1.yaml",
    "parameters": {"actuator_plant": {"alpha": 1.0, "model": "duhem"},
                   "gnnc_controller": {"gamma": [1, 2]}},
}


def make_trajectory(steps: int = STEPS) -> dict[str, np.ndarray]:
    """Random values on every loop topic, with the awkward doubles CDR must keep bit-exact."""
    rng = np.random.default_rng(7)
    trajectory = {name: rng.normal(size=steps) for name in LOOP_TOPICS}
    trajectory["y"][:4] = [-0.0, np.inf, -np.inf, 5e-324]
    trajectory["t"] = np.arange(steps) * TS
    return trajectory


@pytest.fixture(scope="session")
def run_metadata() -> dict:
    """The run description written into ``written_bag``."""
    return METADATA


@pytest.fixture(scope="session")
def trajectory() -> dict[str, np.ndarray]:
    """The trajectory written by ``written_bag``."""
    return make_trajectory()


@pytest.fixture(scope="session")
def written_bag(tmp_path_factory, trajectory) -> Path:
    """A bag written by ``write_trajectory`` (read-only for the tests)."""
    return write_trajectory(tmp_path_factory.mktemp("bags") / "run", trajectory, TS, METADATA)
