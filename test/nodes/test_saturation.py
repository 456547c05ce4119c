"""A saturating lock-step run of the three node processes is the simulation, sample for sample:
the plant reports every step on ``saturation``, and the controller and the compensator pair
y(k+1) and v(k) with the report of step k by count (issue 12, item 4)."""

import numpy as np
import yaml

from hysteresis_control import build
from hysteresis_control.params import node_parameters
from loop_harness import CONFIG, collector, start, stop

#: Every output the nodes wait for an observer on (observers:=1), and the saturation reports.
TOPICS = ("reference", "y", "w", "u", "v", "tracking_error", "compensation_error",
          "sliding_surface", "modulation", "saturation")
#: Example 7.1 with commands clamped to ±4 saturates from step 1291 and enters its safe state
#: at step 1681; the compensator learns of the safe state asynchronously in the nodes, so
#: the comparison stops before it.
STEPS = 1650


def test_a_saturating_lockstep_run_matches_the_simulator_bit_for_bit(tmp_path):
    doc = yaml.safe_load((CONFIG / "example_7_1.yaml").read_text())
    doc["/**/actuator_plant"]["ros__parameters"].update({"actuator.command_min": -4.0,
                                                         "actuator.command_max": 4.0})
    path = tmp_path / "saturating.yaml"
    path.write_text(yaml.safe_dump(doc))
    expected = build.build_loop(node_parameters(path)).run(steps=STEPS)
    assert np.count_nonzero(expected["saturation"]) > 100 and expected.safe_state is None
    args = ("--params-file", str(path), "-p", "observers:=1")
    with collector(TOPICS) as got:
        procs = [start("drnn_compensator", *args), start("gnnc_controller", *args),
                 start("actuator_plant", *args, "-p", f"duration:={STEPS * 1e-3}")]
        try:
            done = got.wait_for("compensation_error", STEPS, timeout=120)
        finally:
            outputs = stop(*procs)
        counts = {name: len(got.samples[name]) for name in TOPICS}
        assert done, f"loop did not finish: {counts}\n" + "\n".join(outputs)
        for name in TOPICS:
            values = np.array(got.samples[name])
            assert values.shape == (STEPS,), name
            np.testing.assert_array_equal(values, expected[name], err_msg=name)
    plant_log = outputs[2]
    assert "saturated: command limit at step 1291" in plant_log
