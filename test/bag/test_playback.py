"""Replay plan and scheduler without ROS: order, selection, remap, offset, clock, pacing."""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from hysteresis_control.bag.playback import build_plan, parse_remap, play
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.writer import write_trajectory


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    trajectory = {"y": np.arange(100.0), "u": -np.arange(100.0)}
    bag = write_trajectory(tmp_path_factory.mktemp("p") / "b", trajectory, 1e-3, {})
    return read_bag(bag, keep_raw=True)


def published(plan, **kwargs):
    out = []
    stats = play(plan, lambda i, data: out.append((plan.topics[i], data)), **kwargs)
    return out, stats


def test_selection_remap_offset_and_generated_clock(bag):
    plan = build_plan(bag, ["y", "/u"], parse_remap(["u:=/cmd"]), start_offset=0.090)
    out, stats = published(plan, rate=None)
    assert [t for t, _ in out[:3]] == ["/clock", "/y", "/cmd"]
    def values(topic):
        return [deserialize_message(d, Float64).data for t, d in out if t == topic]

    assert values("/y") == list(range(90, 100))
    assert values("/cmd") == [-k for k in range(90, 100)]
    clock = [deserialize_message(d, Clock).clock.nanosec for t, d in out if t == "/clock"]
    assert clock == [k * 1_000_000 for k in range(90, 100)]
    assert stats.messages == 30


def test_bag_clock_replayed_as_recorded(bag):
    plan = build_plan(bag, ["/clock", "y"])
    out, _ = published(plan, rate=None)
    assert [t for t, _ in out].count("/clock") == 100  # no generated duplicates
    assert [t for t, _ in out[:4]] == ["/clock", "/y", "/clock", "/y"]


def test_pacing_and_repeat(bag):
    plan = build_plan(bag, ["y"], clock=False)
    out, stats = published(plan, rate=2.0, repeat=2)
    assert len(out) == 200 == stats.messages
    # Paced, never early: 2 × 99 ms of bag time at rate 2 take at least 99 ms. How close to
    # that it gets is a figure of the machine (benchmarks/bench_bag.py, docs/benchmarks.md).
    assert stats.wall_s >= 2 * 0.099 / 2.0
    assert len(stats.lateness_s) == 200 and np.all(stats.lateness_s >= 0)


def test_bad_topic_and_bad_rule(bag):
    with pytest.raises(ValueError, match="not in"):
        build_plan(bag, ["nope"])
    with pytest.raises(ValueError, match="from:=to"):
        parse_remap(["a=b"])


@pytest.mark.parametrize("rate", [None, 1.0])
def test_stop_ends_an_endless_replay_after_the_message_in_flight(bag, rate):
    plan = build_plan(bag, ["y"])
    out = []

    def publish(i, data):
        out.append(data)

    stats = play(plan, publish, rate=rate, repeat=None, stop=lambda: len(out) >= 250)
    # a pass and a quarter (y + /clock), counted exactly
    assert len(out) == 250 and stats.messages == 250
