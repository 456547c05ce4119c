"""Loop timing: figures against a hand-made schedule, in bounded memory."""

import pytest

from hysteresis_control.nodes.timing import WINDOW, LoopTiming


def test_round_trip_jitter_and_stale_commands_from_a_known_schedule():
    timing = LoopTiming(1e-3)
    timing.start(0.0)
    for k in range(3000):
        t = k * 1e-3 + (2e-4 if k % 10 == 0 else 0.0)   # every 10th tick 200 µs late
        timing.tick(t, fresh=k % 100 != 0)                # every 100th without a fresh command
        timing.state_sent(t)
        timing.command_received(t + 3e-4)
    s = timing.summary(3.0)
    assert s["round_trip_p50_us"] == pytest.approx(300.0)
    assert s["jitter_max_us"] == pytest.approx(200.0, abs=1e-6)
    assert s["jitter_p50_us"] == pytest.approx(0.0, abs=1e-6)
    assert s["stale_commands"] == 29 and s["ticks"] == 3000
    assert s["steady_x_real_time"] == pytest.approx(1.0, rel=1e-3)


def test_memory_is_bounded_over_a_long_run():
    timing = LoopTiming(1e-3)
    for k in range(WINDOW + 5000):
        timing.state_sent(k * 1e-3)
        timing.command_received(k * 1e-3 + (1.0 if k == 10 else 1e-4))
    assert timing._rtt.buf.size == WINDOW
    s = timing.summary(0.0)
    assert s["round_trips"] == WINDOW + 5000 and s["round_trip_max_us"] == pytest.approx(1e6)
