"""A lock-step run of the three node processes, or of the composed process whose loop edges
go through the local bus, is the in-process simulation, bit for bit."""

import numpy as np
import pytest

from hysteresis_control import build
from hysteresis_control.params import node_parameters
from loop_harness import CONFIG, collector, start, stop

TOPICS = ("reference", "y", "w", "u", "v", "tracking_error", "compensation_error",
          "sliding_surface", "modulation")
STEPS = 600


@pytest.mark.parametrize(
    "config,composed",
    [("example_7_1.yaml", False), ("example_7_3.yaml", False), ("example_7_1.yaml", True)],
)
def test_lockstep_nodes_match_simulator_bit_for_bit(config, composed):
    path = CONFIG / config
    expected = build.build_loop(node_parameters(path)).run(steps=STEPS)
    args = ("--params-file", str(path), "-p", "observers:=1")
    duration = ("-p", f"duration:={STEPS * 1e-3}")
    with collector(TOPICS) as got:
        procs = (
            [start("composed_loop", *args, *duration)]
            if composed
            else [
                start("drnn_compensator", *args),
                start("gnnc_controller", *args),
                start("actuator_plant", *args, *duration),
            ]
        )
        try:
            done = got.wait_for("compensation_error", STEPS, timeout=90)
        finally:
            outputs = stop(*procs)
        counts = {name: len(got.samples[name]) for name in TOPICS}
        assert done, f"loop did not finish: {counts}\n" + "\n".join(outputs)
        for name in TOPICS:
            values = np.array(got.samples[name])
            assert values.shape == (STEPS,), name
            np.testing.assert_array_equal(values, expected[name], err_msg=name)
