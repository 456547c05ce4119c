"""Issue 5.4, a peer node dies (SIGKILL): in real time the plant applies safe_command after
command_timeout and reports it; in lock-step it reports the stall after lockstep_timeout
instead of hanging; either way the loop resumes when the node is started again."""

import os
import signal

from fault_harness import CLAMP_PLANT, STABLE_PLANT, Probe, wait_until
from loop_harness import start, stop

PLANT = "/actuator_plant"
SAFE = 0.7
ERROR, OK = 2, 0


def _kill(proc):
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()


def _reported(probe, level, text):
    return any(lv == level and text in msg for lv, msg, _ in probe.reports.get(PLANT, []))


def test_realtime_plant_applies_safe_command_while_the_compensator_is_dead():
    # v = clamp(u) shows the command the actuator applied.
    plant_args = (*CLAMP_PLANT, "-p", "command_timeout:=0.2", "-p", f"safe_command:={SAFE}",
                  *STABLE_PLANT)
    # No tracking bound: seconds of safe_command take y off the reference on purpose.
    loop_args = ("-p", "mode:=realtime", "-p", "compensator.kind:=none",
                 "-p", "safety.tracking_bound:=1e6")
    probe = Probe(["v"])
    procs = {
        "compensator": start("drnn_compensator", *loop_args),
        "controller": start("gnnc_controller", *loop_args),
        "plant": start("actuator_plant", *plant_args),
    }
    with probe:
        try:
            assert wait_until(lambda: len(probe.samples["v"]) > 500, 60), "the loop did not start"
            _kill(procs["compensator"])
            assert wait_until(
                lambda: _reported(probe, ERROR, f"applying safe_command = {SAFE}"), 10
            ), probe.reports
            # The probe may lag the 1 kHz stream: skip what was sent before the timeout.
            assert wait_until(lambda: probe.samples["v"][-1] == SAFE, 10)
            n_dead = len(probe.samples["v"])
            assert wait_until(lambda: len(probe.samples["v"]) > n_dead + 200, 10)
            held = probe.samples["v"][n_dead:]
            procs["compensator"] = start("drnn_compensator", *loop_args)
            assert wait_until(lambda: _reported(probe, OK, "commands resumed"), 60), probe.reports
            assert wait_until(lambda: probe.samples["v"][-1] != SAFE, 10)
            # Judge the resumed loop from 3 s on, over 2 s: the restarted node's first moments
            # (its subscriptions still matching) held the plant on safe_command for a few
            # hundred ms in 3 of 7 clean-clone runs, and in 1 of 12 still 1 s after the resume.
            n_back = len(probe.samples["v"])
            assert wait_until(lambda: len(probe.samples["v"]) > n_back + 3000, 20)
            n_back = len(probe.samples["v"])
            assert wait_until(lambda: len(probe.samples["v"]) > n_back + 2000, 20)
            resumed = probe.samples["v"][n_back:]
            counters = probe.counters(PLANT)
        finally:
            outputs = stop(*procs.values())
    assert set(held) == {SAFE}, set(held)
    # The plant applies the loop's commands again. (How often a loaded machine starves the
    # loop past the timeout is a timing figure, not this test's claim.)
    assert any(v != SAFE for v in resumed[-500:]), (
        "the plant stayed on safe_command",
        counters,
        outputs[-1][-3000:],
    )
    assert counters.get("command_timeout", 0) >= 1, counters
    assert "applying safe_command" in outputs[-1], outputs[-1]


def test_lockstep_plant_reports_a_dead_controller_and_resumes_when_it_returns():
    probe = Probe(["y"])
    procs = {
        "compensator": start("drnn_compensator"),
        "controller": start("gnnc_controller"),
        "plant": start("actuator_plant", "-p", "lockstep_timeout:=0.3", "-p", "start_delay:=0.0"),
    }
    with probe:
        try:
            assert wait_until(lambda: len(probe.samples["y"]) > 300, 60), "the loop did not start"
            _kill(procs["controller"])
            k_kill = len(probe.samples["y"])
            # Not the stall at step 0 while the peers compile their kernels: one after the kill.
            assert wait_until(
                lambda: any(
                    lv == ERROR
                    and msg.startswith("loop stalled at step")
                    and int(msg.split()[4].rstrip(":")) >= k_kill - 1
                    for lv, msg, _ in probe.reports.get(PLANT, [])
                ),
                10,
            ), probe.reports
            stalled = len(probe.samples["y"])
            procs["controller"] = start("gnnc_controller")
            assert wait_until(lambda: len(probe.samples["y"]) > stalled + 300, 60), (
                "the loop did not resume"
            )
            assert wait_until(lambda: _reported(probe, OK, "commands resumed"), 5), probe.reports
            assert wait_until(lambda: probe.counters(PLANT).get("peer_returned", 0) >= 1, 5), (
                probe.reports
            )
        finally:
            outputs = stop(*procs.values())
    assert "loop stalled" in outputs[-1] and "Traceback" not in outputs[-1], outputs[-1]
