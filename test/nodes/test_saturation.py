"""A saturating lock-step run of the three node processes is the simulation, sample for sample:
the plant reports every step on ``saturation``, and the controller and the compensator pair
y(k+1) and v(k) with the report of step k by count (issue 12, item 4)."""

import numpy as np
import yaml

from loop_harness import CONFIG, assert_lockstep_matches_simulator

#: Every output the nodes wait for an observer on (observers:=1), and the saturation reports.
TOPICS = ("reference", "y", "w", "u", "v", "tracking_error", "compensation_error",
          "sliding_surface", "modulation", "saturation")
#: Example 7.1 with commands clamped to ±4 (an unstable plant without the authority its
#: reference needs: every compensator's loop diverges there without the tracking bound)
#: saturates from step 1291 and enters its safe state at step 1641 with the default
#: compensator; the compensator learns of the safe state asynchronously in the nodes, so the
#: comparison stops before it.
STEPS = 1620


def test_a_saturating_lockstep_run_matches_the_simulator_bit_for_bit(tmp_path):
    doc = yaml.safe_load((CONFIG / "example_7_1.yaml").read_text())
    doc["/**/actuator_plant"]["ros__parameters"].update({"actuator.command_min": -4.0,
                                                         "actuator.command_max": 4.0})
    path = tmp_path / "saturating.yaml"
    path.write_text(yaml.safe_dump(doc))
    expected, outputs = assert_lockstep_matches_simulator(path, TOPICS, STEPS, timeout=120)
    assert np.count_nonzero(expected["saturation"]) > 100 and expected.safe_state is None
    assert "saturated: command limit at step 1291" in outputs[-1]
