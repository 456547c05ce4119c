"""live_view serves a running loop over the Foxglove WebSocket protocol, as Foxglove sees it.

One real-time composed loop (1 kHz, as a user watches it) for each source of the viewer (the
loop nodes' view feeds, the raw topics), the live_view process and a test
client speaking the protocol; a ROS subscriber hears the same topics directly. The loop
waits until live_view hears its outputs (``observers:=1``), so the viewer sees it from the
start.
"""

import json
import os
import random
import socket
import threading
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.node import Node

from bag_ros_helpers import thread_policies
from hysteresis_control.nodes.raw_intake import RawIntake
from hysteresis_control.params import LIVE_VIEW_PARAMETERS
from hysteresis_control.topics import (
    DIAGNOSTICS_TOPIC,
    FLOAT64,
    LOOP_QOS,
    LOOP_TOPICS,
    decode,
    topic_type,
)
from hysteresis_control.view.client import FoxgloveClient, MessageData
from hysteresis_control.view.decimation import Decimator
from loop_harness import CONFIG, start, stop

RATE_HZ = 100.0
RUN_S = 12.0
EDGE_S = 0.5     # the rate is counted between the first and last sample, less this at each end
VIEW_TOPICS = next(spec.default for spec in LIVE_VIEW_PARAMETERS if spec.name == "topics")


def free_port() -> int:
    """A port in 18000-18999 that nothing listens on now (tests may run side by side)."""
    for port in random.sample(range(18000, 19000), 1000):
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", port)) != 0:
                return port
    raise RuntimeError("no free port in 18000-18999")


def listening_address(port: int) -> str:
    """The local address a TCP socket listens on at ``port`` (hex, as /proc/net/tcp has it)."""
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        address, hex_port = local.split(":")
        if state == "0A" and int(hex_port, 16) == port:
            return address
    raise AssertionError(f"nothing listens on port {port}")


class DirectListener:
    """Every sample of the loop topics, heard over ROS as the recorder hears them (raw, taken in
    batches by a thread of its own: a callback per sample falls behind a lock-step loop)."""

    def __init__(self) -> None:
        # a context of its own: another test of the session may hold the default one
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node("test_direct_listener", context=self.context)
        self.samples: dict[str, list[float]] = {topic: [] for topic in LOOP_TOPICS}
        self._intake = RawIntake(self.node)
        for topic in LOOP_TOPICS:
            self._intake.subscribe(topic, FLOAT64, LOOP_QOS.to_rclpy())
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._take)
        self._thread.start()

    def _take(self) -> None:
        while not self._stop.wait(0.02):
            for topic, samples in zip(LOOP_TOPICS, self._intake.take()):
                self.samples[topic] += [decode(data) for data, _ in samples]

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self._intake.close()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


class Watcher:
    """The test client: takes every channel, subscribes to all, records what arrives."""

    def __init__(self, client: FoxgloveClient, topics: int) -> None:
        self.client = client
        self.topics = client.subscribe_all(topics)
        self.received: dict[int, list[MessageData]] = {sub: [] for sub in self.topics.values()}
        self._stop = False
        self._thread = threading.Thread(target=self._listen, daemon=True)
        self._thread.start()

    def _listen(self) -> None:
        while not self._stop:
            try:
                message = self.client.receive()
            except TimeoutError:   # the loop has not started yet
                continue
            except OSError:   # closed
                return
            if isinstance(message, MessageData):
                self.received[message.subscription].append(message)

    def messages(self, topic: str) -> list[MessageData]:
        return self.received[self.topics[topic]]

    def close(self) -> None:
        self._stop = True
        self.client.close()
        self._thread.join(timeout=15)


@pytest.fixture(scope="module", params=["feed", "raw"])
def live_run(request):
    """Run the loop once with the viewer, taking the loop topics from the view feeds or raw:
    (watcher, direct samples, live_view's output, port, the address it listened on, the loop's
    stats, the scheduling policy of each viewer thread after the run). Whichever of the two
    rates does not apply to the source is set far off RATE_HZ, so that a viewer which took its
    samples the other way would miss the rate test."""
    source = request.param
    port = free_port()
    direct = DirectListener()
    view_rate, rate = (RATE_HZ, RATE_HZ / 4) if source == "feed" else (RATE_HZ / 4, RATE_HZ)
    view = start("live_view", "-p", f"port:={port}", "-p", f"rate:={rate}",
                 "-p", f"source:={source}")
    try:
        watcher = Watcher(FoxgloveClient.when_up("127.0.0.1", port), len(VIEW_TOPICS))
        address = listening_address(port)
        loop = start("composed_loop", "--params-file", str(CONFIG / "example_7_1.yaml"),
                     "-p", "mode:=realtime", "-p", "observers:=1", "-p", f"duration:={RUN_S}",
                     "-p", f"view_rate:={view_rate}")
        try:
            loop.wait(timeout=300)
        finally:
            loop_output = stop(loop)[0]
        assert loop.returncode == 0, loop_output
        time.sleep(1.0)   # the last samples on their way
        policies = thread_policies(view.pid)
        watcher.close()
    finally:
        view_output = stop(view)[0]
        direct.close()
    stats = json.loads(loop_output.split("loop finished: ", 1)[1].splitlines()[0])
    return watcher, direct, view_output, port, address, stats, policies


def test_every_viewer_thread_runs_only_on_cpu_time_the_loop_leaves(live_run):
    policies = live_run[6]
    assert any(name.startswith("dds.") for name in policies), policies   # Fast DDS's included
    assert set(policies.values()) == {5}, policies   # SCHED_IDLE


def test_server_binds_to_localhost_and_says_so(live_run):
    _, _, output, port, address, *_ = live_run
    assert address == "0100007F"   # 127.0.0.1
    assert f"ws://127.0.0.1:{port} (this machine only)" in output


def test_a_channel_with_the_ros_schema_for_every_topic(live_run):
    watcher = live_run[0]
    expected = {"/" + t.lstrip("/") for t in VIEW_TOPICS}
    assert set(watcher.topics) == expected
    for channel in watcher.client.channels.values():
        assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg"
        assert channel["schemaName"] == topic_type(channel["topic"])
    y = next(c for c in watcher.client.channels.values() if c["topic"] == "/y")
    assert y["schema"] == "float64 data\n"


@pytest.mark.parametrize("topic", LOOP_TOPICS)
def test_each_loop_topic_arrives_at_the_viewer_rate(live_run, topic):
    """Counted by the server's log times while the loop ran. The target presumes a loop that
    publishes every millisecond: one that stalled (a machine far beyond its two cores) has
    periods with nothing to forward, and the test says so instead of failing."""
    watcher, stats = live_run[0], live_run[5]
    stalled = stats.get("stall_missed_steps", 0) / stats["steps"]
    if stalled > 0.05:
        pytest.skip(f"the loop itself stalled for {100 * stalled:.0f} % of its steps (load "
                    f"{os.getloadavg()[0]:.1f}): no viewer rate to measure")
    stamps = [m.log_time_ns for m in watcher.messages("/" + topic)]
    assert stamps, f"nothing arrived on /{topic}"
    start_ns, end_ns = stamps[0] + EDGE_S * 1e9, stamps[-1] - EDGE_S * 1e9
    count = sum(start_ns <= t < end_ns for t in stamps)
    expected = RATE_HZ * (end_ns - start_ns) * 1e-9
    assert abs(count - expected) <= 0.1 * expected, (count, expected)


@pytest.mark.parametrize("topic", LOOP_TOPICS)
def test_values_are_samples_heard_over_ros_in_order(live_run, topic):
    """Each value shown is one the loop published, in order; the direct subscriber may have
    lose a few of its own on a loaded machine (reliable, but starved)."""
    viewed = [decode(m.payload) for m in live_run[0].messages("/" + topic)]
    heard = live_run[1].samples[topic]
    assert len(viewed) > 2 * RATE_HZ
    # the direct subscriber may match the loop's publishers later than the viewer does (in a
    # clean checkout the loop's first run also compiles its kernels): what it never heard
    # before its first sample cannot be checked
    heard_set = set(heard)
    first = next((i for i, value in enumerate(viewed) if value in heard_set), len(viewed))
    viewed = viewed[first:]
    assert len(viewed) > RATE_HZ, f"the direct subscriber heard nothing of the first {first}"
    position, unheard = 0, 0
    for value in viewed:
        try:
            position = heard.index(value, position) + 1
        except ValueError:
            unheard += 1
    assert unheard <= 0.05 * len(viewed), f"{unheard} of {len(viewed)} never heard, or out of order"


def test_diagnostics_are_forwarded(live_run):
    assert live_run[0].messages(DIAGNOSTICS_TOPIC), "no /diagnostics from the composed loop"


def test_decimation_keeps_each_topics_first_sample_of_every_period_of_one_grid():
    decimator = Decimator(100.0, 2)
    ms = 1_000_000
    kept = [t for t in range(0, 50 * ms, ms) if decimator.keep(0, t)]
    assert kept == [0, 10 * ms, 20 * ms, 30 * ms, 40 * ms]
    # A topic heard from 3.5 ms on, with a 25 ms gap: the same periods, one sample each.
    stamps = [3_500_000, 4_500_000, 12_500_000, 13_500_000, 38_500_000, 39_500_000, 41_000_000]
    kept = [t for t in stamps if decimator.keep(1, t)]
    assert kept == [3_500_000, 12_500_000, 38_500_000, 41_000_000]
