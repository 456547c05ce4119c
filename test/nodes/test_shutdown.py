"""Stopping a node: a signal ends the spin between callbacks, and the final report gets out.

Against rclpy's own handlers (which shut the context down at once) the plant could
publish no final report, and samples its subscribers had not yet acknowledged were lost.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from std_msgs.msg import String

from fault_harness import wait_until
from hysteresis_control.nodes.shutdown import stop_on_signals
from hysteresis_control.topics import LATCHED_QOS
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


def test_sigint_mid_run_ends_cleanly_with_the_final_report_delivered():
    # That every sample reaches a subscriber through a SIGINT is test_soak's job (the real
    # recorder, every step in the bag); a Python collector here fell behind a 1-2.5 kHz loop
    # too often to count on it.
    ns = "/shutdown_test"
    collector = Collector(["y"], namespace=ns)
    reports = []
    collector.node.create_subscription(
        String, "loop_stats", lambda m: reports.append(json.loads(m.data)), LATCHED_QOS.to_rclpy()
    )
    common = (
        "--params-file",
        str(CONFIG / "example_7_1.yaml"),
        "-p",
        "duration:=0.0",
        "-p",
        "start_delay:=0.5",
    )
    procs = [
        start(name, *common, namespace=ns)
        for name in ("drnn_compensator", "gnnc_controller", "actuator_plant")
    ]
    try:
        assert collector.wait_for("y", 500, timeout=60), [p.poll() for p in procs]
        outputs = stop(procs[2], *procs[:2])  # the plant first: time stops at a step boundary
        assert [p.returncode for p in procs] == [0, 0, 0], outputs
        assert wait_until(lambda: reports and reports[-1]["final"], 5.0), (
            reports[-1:],
            outputs[0][-2000:],
        )
        assert reports[-1]["steps"] >= 500 and "loop stopped" in outputs[0], outputs[0][-2000:]
    finally:
        stop(*procs)
        collector.close()


STUCK_CLOSE = """
import ctypes, time
from hysteresis_control.nodes.shutdown import close_deadline
with close_deadline(lambda: {status}, timeout_s=0.5):
    {hang}
"""


@pytest.mark.parametrize(
    ("hang", "status", "expected", "says"),
    [
        ("time.sleep(30)", 0, 0, "closing did not finish within 0.5 s"),
        # libc's sleep called through PyDLL keeps the GIL: only the C-level backstop can act
        ("ctypes.PyDLL(None).sleep(30)", 0, 1, "Timeout"),
    ],
    ids=["releases-the-gil", "holds-the-gil"],
)
def test_a_stuck_close_ends_the_process_with_its_stacks(hang, status, expected, says):
    script = STUCK_CLOSE.format(status=status, hang=hang)
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=20)
    assert done.returncode == expected, done.stderr
    assert time.monotonic() - started < 10
    assert says in done.stderr and "line 5" in done.stderr, done.stderr  # where it hung
