"""``drnn_identifier`` as a real process: a bag's u and v replayed into it give the core
identifier's e_m to the last bit, and the Table 4.1 metric meets its target."""

import subprocess
import sys
import time

import numpy as np

from fault_harness import wait_until
from hysteresis_control.bag.writer import write_trajectory
from hysteresis_control.core.drnn import DRNNIdentifier
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.tools.excite import excitation
from loop_harness import collector, start, stop

TS = 1e-3


def test_replayed_bag_is_identified_exactly_as_in_process(tmp_path):
    u = excitation("sine", amplitude=2.0, ts=TS, periods=3)
    v = DuhemHysteresis(1.0, 3.1635, 0.345).run(u)
    bag = write_trajectory(tmp_path / "experiment", {"u": u, "v": v}, TS, {})
    reference = DRNNIdentifier.for_data(u, v)
    expected = np.array([(reference.predict(a), reference.learn(b))[1] for a, b in zip(u, v)])
    with collector(["identification_error"]) as probe:
        node = start("drnn_identifier", "-p", f"identifier.theta:={reference.theta!r}")
        try:
            assert wait_until(lambda: probe.node.count_publishers("/identification_error") >= 1, 60)
            time.sleep(0.5)   # matched in the graph; let DDS match on the subscriber's side too
            play = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "hysteresis_control.cli",
                    "play",
                    str(bag),
                    "--topics",
                    "u",
                    "v",
                    "--no-clock",
                    "--rate",
                    "2",
                    "--wait",
                    "30",
                ],
                capture_output=True,
                text=True,
                timeout=120,
            )
            assert play.returncode == 0, play.stderr
            assert probe.wait_for("identification_error", len(u), 60), len(
                probe.samples["identification_error"]
            )
        finally:
            output = stop(node)[0]
    np.testing.assert_array_equal(probe.samples["identification_error"], expected)
    last = slice(len(u) - 6283, None)
    assert np.max(np.abs(expected[last])) / np.ptp(v[last]) <= 0.05e-2
    assert f"identified {len(u)} samples" in output and "% of the range of v" in output, output


def test_a_non_finite_pair_is_not_learned_from_and_is_reported():
    from fault_harness import Probe

    with Probe(["identification_error"]) as probe:
        node = start("drnn_identifier")
        try:
            probe.publish("u", [0.5, np.nan, 0.7, 0.9], timeout=60)
            probe.publish("v", [0.4, 0.1, np.inf, 1.0])
            assert wait_until(lambda: len(probe.samples["identification_error"]) == 2, 30)
            assert wait_until(
                lambda: probe.counters("/drnn_identifier").get("rejected_pair") == 2, 5
            ), probe.reports
        finally:
            output = stop(node)[0]
    errors = probe.samples["identification_error"]
    assert all(np.isfinite(errors)) and errors[0] == 0.4 - DRNNIdentifier(
        theta=40.0, learning_rate="normalised", mu=1.6, spread_input_weights=False
    ).predict(0.5)
    assert "rejected_pair" in output and "identified 2 samples" in output, output
