"""A lock-step run of the three node processes, or of the composed process whose loop edges
go through the local bus, is the in-process simulation, bit for bit."""

import pytest

from hysteresis_control.topics import LOOP_TOPICS as TOPICS
from loop_harness import CONFIG, assert_lockstep_matches_simulator

STEPS = 600


@pytest.mark.parametrize(
    "config,composed",
    [("example_7_1.yaml", False), ("example_7_3.yaml", False), ("example_7_1.yaml", True)],
)
def test_lockstep_nodes_match_simulator_bit_for_bit(config, composed):
    assert_lockstep_matches_simulator(CONFIG / config, TOPICS, STEPS, composed)
