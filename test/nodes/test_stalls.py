"""Issue 14.5, real time through stalls, injected with SIGSTOP/SIGCONT of one node's process:
a stalled controller's backlog is passed over (no burst of commands computed from old
states) and nothing learns from the held ticks; a stalled plant skips the periods it missed
and does not mistake its own stall for a silent peer; in the loop's safe state the plant halts
on safe_command (unless told to keep stepping)."""

import json
import os
import signal
import time

import pytest

from fault_harness import Probe, wait_until
from loop_harness import start, stop

PLANT, CONTROLLER, COMPENSATOR = "/actuator_plant", "/gnnc_controller", "/drnn_compensator"


def _freeze(proc, seconds):
    os.killpg(proc.pid, signal.SIGSTOP)
    time.sleep(seconds)
    os.killpg(proc.pid, signal.SIGCONT)


def _final_stats(output):
    """The plant's final loop_stats: of a run stopped from outside, or of one that finished."""
    marks = ("loop stopped: ", "loop finished: ")
    line = next(line for line in output.splitlines() if any(m in line for m in marks))
    return json.loads(line.split(next(m for m in marks if m in line), 1)[1])


def _steps(probe):
    """Plant ticks so far, from its /diagnostics (a probe taking every sample would lag and,
    10 000 behind on a loaded machine, lose some)."""
    return probe.counters(PLANT).get("ticks", 0)


def _stalled_run(node, seconds, *params, bounded=False):
    """The real-time loop for 4 s, ``node`` frozen for ``seconds``, 3 s more; (probe, the
    plant's final stats). ``bounded``: with the default tracking bound."""
    # A frozen peer takes y off the reference for real: what is judged then is what the
    # nodes do with the stall, without a tracking bound.
    bound = () if bounded else ("-p", "safety.tracking_bound:=1e6")
    args = ("-p", "mode:=realtime", *bound, *params)
    procs = {name: start(name, *args)
             for name in ("drnn_compensator", "gnnc_controller", "actuator_plant")}
    probe = Probe([])
    with probe:
        try:
            started = wait_until(lambda: _steps(probe) > 4000, 90)
            if started:
                _freeze(procs[node], seconds)
                n = _steps(probe)
                resumed = wait_until(lambda: _steps(probe) > n + 2000, 60)
                time.sleep(1.5)   # the last /diagnostics
        finally:
            outputs = stop(*procs.values())
    assert started and resumed, "\n".join(out[-1500:] for out in outputs)
    return probe, _final_stats(outputs[-1])


@pytest.mark.parametrize("catch_up", [True, False], ids=["catch-up", "without"])
def test_a_stalled_controller_catches_up_without_a_burst_of_old_commands(catch_up):
    # stall_gap 10 s: no gap counts as a stall, every queued sample is answered (today's fault).
    probe, stats = _stalled_run("gnnc_controller", 0.5,
                                *(() if catch_up else ("-p", "stall_gap:=10.0")))
    unanswered = stats["ticks"] - stats["commands_received"]
    controller, compensator = probe.counters(CONTROLLER), probe.counters(COMPENSATOR)
    if catch_up:
        # The y queued behind the stall (one a tick; fewer than 500 on a loaded machine) got
        # no w, so the plant got no u for them.
        assert controller.get("backlog_passed", 0) >= 100, controller
        assert unanswered >= controller["backlog_passed"] - 20, (unanswered, controller, stats)
    else:
        # Every queued y was answered: the plant took the commands in bursts.
        assert "backlog_passed" not in controller and stats["largest_burst"] >= 10, (controller,
                                                                                      stats)
    # The ticks held through the stall taught nothing, either way: one sample of each node per
    # stale tick (less the last second's, not yet reported).
    stale = stats["stale_commands"]
    assert stale >= 100, stats
    assert controller["steps_without_adaptation"] >= 0.8 * stale - 50, (controller, stale)
    assert compensator["v_without_learning"] >= 0.8 * stale - 50, (compensator, stale)


def test_a_stalled_plant_skips_the_periods_it_missed_and_applies_no_safe_command():
    # Frozen 6 s, longer than command_timeout: its peers were not silent, it was. Its time
    # stood still with it, so the loop keeps within its tracking bound.
    probe, stats = _stalled_run("actuator_plant", 6.0, "-p", "command_timeout:=5.0",
                                bounded=True)
    assert stats["stalls"] >= 1 and stats["longest_stall_ms"] >= 5900, stats
    assert stats["stall_missed_steps"] >= 5800, stats
    assert "command_timeout" not in probe.counters(PLANT), probe.counters(PLANT)
    assert probe.counters(PLANT)["stalls"] >= 1 and not stats["halted_on_safe_state"], stats


@pytest.mark.parametrize("halt", [True, False], ids=["halt", "keep-stepping"])
def test_the_real_time_plant_halts_bounded_in_the_loops_safe_state(halt):
    # A tracking bound no loop meets: the controller enters the safe state at once. The run
    # has a duration it cannot reach: a halted plant ends it (the process exits by itself).
    args = ("-p", "mode:=realtime")
    procs = [start("drnn_compensator", *args),
             start("gnnc_controller", *args, "-p", "safety.tracking_bound:=1e-9"),
             start("actuator_plant", *args, "-p", f"halt_on_safe_state:={str(halt).lower()}",
                   "-p", "duration:=600.0")]
    plant = procs[-1]
    probe = Probe([])
    with probe:
        try:
            entered = wait_until(lambda: any("safe state" in msg for _, msg, _
                                             in probe.reports.get(CONTROLLER, [])), 90)
            reported = halt   # a plant halted in its first ticks may end before its first report
            if halt:
                went_on = not wait_until(lambda: plant.poll() is not None, 30)
            else:
                reported = wait_until(lambda: _steps(probe) > 0, 30)
                time.sleep(1.5)
                before = _steps(probe)
                went_on = wait_until(lambda: _steps(probe) > before + 1000, 30)
        finally:
            outputs = stop(*procs)
    assert entered and reported, (outputs[1][-2000:], outputs[-1][-2000:])
    stats = _final_stats(outputs[-1])
    assert went_on != halt and stats["halted_on_safe_state"] == halt, stats
    if halt:
        assert stats["steps"] < stats["planned_steps"] and "plant halted" in outputs[-1], stats
        assert plant.returncode == 0, outputs[-1][-2000:]
