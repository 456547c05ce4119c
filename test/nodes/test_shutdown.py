"""Stopping a node: a signal ends the spin between callbacks, and the samples get out.

Against rclpy's own handlers (which shut the context down at once) the plant could
publish no final report, and samples its subscribers had not yet acknowledged were lost.
"""

import json
import os
import signal
import threading

import pytest
from std_msgs.msg import String

from hysteresis_control.nodes.qos import LATCHED_QOS
from hysteresis_control.nodes.shutdown import stop_on_signals
from fault_harness import wait_until
from loop_harness import CONFIG, Collector, start, stop


def test_first_signal_requests_a_stop_second_interrupts_and_handlers_are_restored():
    before = signal.getsignal(signal.SIGINT)
    with stop_on_signals() as requested:
        os.kill(os.getpid(), signal.SIGTERM)
        assert wait_until(requested.is_set, 1.0, poll=0.001)
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            threading.Event().wait(1.0)   # the handler runs in the main thread, here
    assert signal.getsignal(signal.SIGINT) is before


def test_sigint_mid_run_leaves_every_sample_and_the_final_report_with_the_subscribers():
    ns = "/shutdown_test"
    collector = Collector(["y", "v", "u", "w"], namespace=ns)
    reports = []
    collector.node.create_subscription(String, "loop_stats", lambda m: reports.append(json.loads(m.data)),
                                       LATCHED_QOS)
    # The loop waits for its peers only; start_delay lets this collector match too, so it
    # misses no step (with 0 it missed the first ~1150 y, v, u once). Real time, 1 kHz: a
    # lock-step loop at ~2.5 kHz outran this Python collector until its DDS reader dropped
    # samples that the plant could no longer repair within its 2 s flush.
    common = ("--params-file", str(CONFIG / "example_7_1.yaml"), "-p", "duration:=0.0", "-p", "start_delay:=2.0",
              "-p", "mode:=realtime")
    procs = [start(name, *common, namespace=ns) for name in ("drnn_compensator", "gnnc_controller", "actuator_plant")]
    try:
        # Short, so a Python collector slower than the loop never lags by its 10 000-sample queue.
        assert collector.wait_for("y", 500, timeout=60), [p.poll() for p in procs]
        plant = procs[2]
        outputs = stop(plant, *procs[:2])   # the plant first: it stops between two ticks
        assert [p.returncode for p in procs] == [0, 0, 0], outputs
        assert wait_until(lambda: reports and reports[-1]["final"], 5.0), (reports[-1:], outputs[0][-2000:])
        steps = reports[-1]["steps"]
        assert wait_until(lambda: len(collector.samples["v"]) >= steps, 20.0), (
            steps, {name: len(values) for name, values in collector.samples.items()}, outputs[0][-2000:])
        counts = {name: len(values) for name, values in collector.samples.items()}
        # Every tick's y and v; each command answered, but for the one in flight at the stop.
        assert counts["y"] == steps and counts["v"] == steps, (steps, counts)
        assert steps - 1 <= counts["u"] <= steps + 1 and steps - 1 <= counts["w"] <= steps + 1, (steps, counts)
    finally:
        stop(*procs)
        collector.close()
