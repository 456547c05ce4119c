"""Loop timing: figures against a hand-made schedule, in bounded memory."""

import pytest

from hysteresis_control.nodes.timing import WINDOW, CatchUp, LoopTiming, health_figures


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
    assert s["stale_commands"] == 29 and s["ticks"] == 3000 and s["commands_received"] == 3000
    assert s["steady_x_real_time"] == pytest.approx(1.0, rel=1e-3)


def test_memory_is_bounded_over_a_long_run():
    timing = LoopTiming(1e-3)
    for k in range(WINDOW + 5000):
        timing.state_sent(k * 1e-3)
        timing.command_received(k * 1e-3 + (1.0 if k == 10 else 1e-4))
    assert timing._rtt.buf.size == WINDOW
    s = timing.summary(0.0)
    assert s["round_trips"] == WINDOW + 5000 and s["round_trip_max_us"] == pytest.approx(1e6)


def test_a_stall_of_the_plant_is_counted_with_the_periods_it_skipped():
    timing = LoopTiming(1e-3, stall_gap=0.02)
    ticks = [k * 1e-3 for k in range(100)] + [0.399 + k * 1e-3 for k in range(100)]  # 300 ms frozen
    for k, t in enumerate(ticks):
        timing.tick(t, fresh=k < 150)
    s = timing.summary(0.5)
    assert (s["stalls"], s["stall_missed_steps"]) == (1, 299)
    assert s["longest_stall_ms"] == pytest.approx(300.0)
    assert timing.stale_run == 50 and s["stale_commands"] == 50
    assert health_figures(s)["stall_missed_steps"] == 299


def _answers(arrivals, ts=1e-3, stall_gap=0.02):
    catch_up = CatchUp(ts, stall_gap)
    return [catch_up.answer(t) for t in arrivals], catch_up


def test_a_punctual_stream_with_jitter_is_answered_sample_for_sample():
    arrivals = [
        k * 1e-3 + (9e-4 if k % 7 == 0 else 0.0) for k in range(2000)
    ]  # late, then two close
    answered, catch_up = _answers(arrivals)
    assert all(answered) and catch_up.stalls == 0 and catch_up.passed == 0


def test_the_backlog_behind_a_stall_of_the_node_is_passed_over_until_samples_come_at_pace():
    # 100 punctual samples; the node sleeps 300 ms; the 300 queued samples come 20 µs apart,
    # then the stream is punctual again.
    arrivals = [k * 1e-3 for k in range(100)]
    arrivals += [0.399 + j * 2e-5 for j in range(300)]
    arrivals += [arrivals[-1] + (j + 1) * 1e-3 for j in range(100)]
    answered, catch_up = _answers(arrivals)
    assert all(answered[:100]) and not any(answered[100:400]) and all(answered[400:])
    assert (catch_up.stalls, catch_up.passed) == (1, 300)


def test_a_preempted_catch_up_answers_the_paced_sample_and_catches_a_long_rest():
    arrivals = [k * 1e-3 for k in range(10)]
    arrivals += [0.109 + j * 2e-5 for j in range(50)] + [0.113]  # interrupted for 2 ms
    arrivals += [0.113 + (j + 1) * 2e-5 for j in range(50)]  # the rest of the backlog
    arrivals += [0.115 + j * 1e-3 for j in range(20)]
    answered, _ = _answers(arrivals)
    # The paced sample ends the backlog; of the 50 back to back behind it, what comes after
    # stall_gap / ts = 20 in a row is passed over again.
    assert answered[60] and not any(answered[10:60]) and all(answered[61:81])
    assert not any(answered[81:111]) and all(answered[111:])


def test_after_a_stall_of_the_producer_one_sample_is_passed_over():
    # The producer (the plant) was frozen: nothing was queued, samples come at pace at once,
    # with jitter (every fifth late, the next one close behind it).
    arrivals = [k * 1e-3 for k in range(10)] + [
        0.309 + k * 1e-3 + (8e-4 if k % 5 == 1 else 0.0) for k in range(300)
    ]
    answered, catch_up = _answers(arrivals)
    assert answered.count(False) == 1 and not answered[10] and catch_up.stalls == 1


def test_a_node_persistently_slower_than_the_loop_passes_over_what_piled_up():
    # No long gap: the node takes 1.3 ms per sample for 0.2 s, so its queue grows; it then
    # takes what piled up back to back (20 µs apart).
    arrivals = [k * 1.3e-3 for k in range(150)]
    arrivals += [arrivals[-1] + (j + 1) * 2e-5 for j in range(60)]
    arrivals += [arrivals[-1] + (j + 1) * 1e-3 for j in range(10)]
    answered, catch_up = _answers(arrivals)
    assert all(answered[:170]) and not any(answered[170:210]) and all(answered[210:])
    assert catch_up.stalls == 0 and catch_up.passed == 40
