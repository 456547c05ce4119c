"""``bag_recorder``: record loop topics to a rosbag2 MCAP bag, exactly as received.

Subscriptions are ``raw=True``: rclpy hands over the CDR bytes, which go to the bag
unchanged (no deserialization). The recorder takes what arrived every
:data:`~hysteresis_control.nodes.raw_intake.POLL_PERIOD_S` in one batch instead of waking
for each message (:class:`~hysteresis_control.nodes.raw_intake.RawIntake`), and stamps each
message with the time DDS received it, so batching changes no stamp; the batch is written in
order of receipt.

With ``use_sim_time:=true`` (a lock-step run) a message is stamped with the step it
belongs to: the last ``/clock`` published before it, looked up by the message's own
publication time and only once a later ``/clock`` has arrived, so neither the recorder's
lag nor the order in which topics arrive moves a stamp. The topics of
:data:`~hysteresis_control.topics.AFTER_THE_STEP` answer the step before theirs and
are stamped one ``ts`` after their predecessor at least, so the run's last ``v``, after
which no clock comes, is at ``steps * ts`` as in ``simulate --bag``.

Chunks are written to disk once their oldest message is ``chunk_duration`` old (and at
1 MiB), so a recorder killed with SIGKILL loses at most that much of each topic; the bag
it leaves is made whole by ``hysteresis-control repair``.

Parameters: :data:`RECORDER_PARAMETERS` (``--help`` and the README print them). With
``batch_scheduling`` (the default) every thread, DDS's included, runs under SCHED_BATCH: a
recorder thread woken by a message does not preempt the loop node running on that CPU,
but waits until it blocks and then takes every message that arrived meanwhile, instead of
a wake-up each. SCHED_BATCH keeps a normal share of a busy CPU, so the recorder is not
starved. Only the ``bag_recorder`` process is moved; a recorder created inside another
process (tests, tools) is not. What the recorder costs beside the loop, and how it was
measured: docs/benchmarks.md (benchmarks/bench_bag.py).

On SIGINT or SIGTERM the recorder stops, takes what is already queued in its
subscriptions, then closes the bag (metadata.yaml + MCAP summary). QoS: reliable,
volatile, keep-last 10 000 (see :data:`hysteresis_control.topics.LOOP_QOS`): 10 s of
messages may wait between two batches.
"""

from __future__ import annotations

import json
import operator
import os
import time
from bisect import bisect_right
from pathlib import Path
from typing import Any

from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter

from hysteresis_control.bag.cdr import clock_ns
from hysteresis_control.bag.errors import BagError
from hysteresis_control.bag.writer import BagTopic, BagWriter, default_bag_path
from hysteresis_control.nodes.base import declare_spec
from hysteresis_control.nodes.dds_profiles import slow_acknack_environment
from hysteresis_control.nodes.raw_intake import POLL_PERIOD_S, BatchedNode, run_batched
from hysteresis_control.params import ParameterSpec
from hysteresis_control.topics import (
    AFTER_THE_STEP,
    APPLIED_TOPIC,
    CLOCK_QOS,
    CLOCK_TOPIC,
    LOOP_STATS_TOPIC,
    LOOP_TOPICS,
    qos_of,
    topic_type,
)

__all__ = ["BagRecorder", "ClockHistory", "DEFAULT_TOPICS", "RECORDER_PARAMETERS", "main"]

DEFAULT_TOPICS = (*LOOP_TOPICS, APPLIED_TOPIC, LOOP_STATS_TOPIC, CLOCK_TOPIC)
RECORDER_PARAMETERS = (
    ParameterSpec("topics", DEFAULT_TOPICS, "topics to record (relative names resolve in the "
                  "node's namespace): by default the loop topics, u_applied (real time), "
                  "loop_stats and /clock (lock-step). Quote names on the command line "
                  "(-p \"topics:=['y','u']\"): YAML reads a bare y as true", item=str),
    ParameterSpec("output_dir", "bags", "parent folder of the bag"),
    ParameterSpec("run_name", "", "bag folder name (empty: run_<date>_<time>); an existing bag "
                  "is never overwritten"),
    ParameterSpec("metadata_json", "{}", "JSON object describing the run (mode, config file, "
                  "every node's parameters, …), stored in the bag's custom_data and /run_info"),
    ParameterSpec("batch_scheduling", True, "run every thread under SCHED_BATCH: a message that "
                  "arrives while a loop node runs waits for it to block and is taken with the "
                  "others, instead of preempting it; no privilege needed"),
    ParameterSpec("view", False, "also serve the recorded loop to Foxglove from this process "
                  "(a live_view node beside the recorder, taking its parameters host, port, rate "
                  "and topics): one DDS participant for both, so the loop's writers deliver each "
                  "sample once for the two instead of once more for a separate viewer"),
    ParameterSpec("chunk_duration", 0.5, "a chunk of the bag is written to disk once its oldest "
                  "message is this old (or at 1 MiB), so a recorder killed with SIGKILL loses at "
                  "most this much of each topic; shorter chunks compress less", unit="s",
                  low=0.05, high=60.0),
)
SETTLE_NS = 1_000_000
"""Messages younger than this wait for the next batch (see :meth:`BagRecorder.record`)."""
DRAIN_IDLE_S = 0.05
"""After a stop signal, the bag closes once no message arrived for this long…"""
DRAIN_LIMIT_S = 2.0
"""…or after this long, if publishers are still running."""
Record = tuple[int, BagTopic | None, bytes]
"""A message taken: its order stamp (ns), its bag topic (None: not recorded), its CDR."""
_ORDER_STAMP = operator.itemgetter(0)


class BagRecorder(BatchedNode):
    """Node writing every message of its topics to one bag.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).
    """

    NAME = "bag_recorder"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        values = {spec.name: declare_spec(self, spec) for spec in RECORDER_PARAMETERS}
        topics, output_dir, run_name = values["topics"], values["output_dir"], values["run_name"]
        metadata = json.loads(values["metadata_json"])
        self.scheduling = "batch" if values["batch_scheduling"] else "normal"
        resolved = [self.resolve_topic_name(topic) for topic in topics]
        metadata.setdefault("recorder", {"topics": resolved, "namespace": self.get_namespace()})
        self.path = default_bag_path(run_name or None, Path(output_dir))
        self.received = 0
        self.unknown_step = 0   # messages published before the first /clock received
        self._sim_time = self.get_parameter("use_sim_time").value
        self._clocks = ClockHistory()
        self._order = "source_timestamp" if self._sim_time else "received_timestamp"
        self._held: list[Record] = []
        # Checked once a poll: flushing a poll early keeps every message within the bound.
        self._chunk_ns = round((values["chunk_duration"] - 2 * POLL_PERIOD_S) * 1e9)
        self._unflushed_since: int | None = None   # order stamp of the oldest unflushed message
        ts = metadata.get("ts")
        self._step_ns = round(float(ts) * 1e9) if ts else 0
        self._last_stamp: dict[str, int] = {}
        # /run_info is stamped with the start of the recording, so the bag's time span is the run's.
        self._bag = BagWriter(self.path, metadata, metadata.get("ts"),
                              start_ns=self.get_clock().now().nanoseconds).__enter__()
        # Per subscription, in the intake's order: its bag topic (None: /clock for time only)
        # and whether its samples go into the clock history (lock-step /clock).
        self._readers: list[tuple[BagTopic | None, bool]] = []
        for topic in resolved:
            msgtype = topic_type(topic)
            qos = qos_of(msgtype)
            self.intake.subscribe(topic, msgtype, qos.to_rclpy())
            clock = self._sim_time and topic == CLOCK_TOPIC
            self._readers.append((self._bag.add_topic(topic, msgtype, qos), clock))
        if self._sim_time and CLOCK_TOPIC not in resolved:
            self.intake.subscribe(CLOCK_TOPIC, topic_type(CLOCK_TOPIC), CLOCK_QOS.to_rclpy())
            self._readers.append((None, True))
        self.get_logger().info(f"recording {len(resolved)} topics to {self.path}")
        self._view: BatchedNode | None = None
        if values["view"]:
            from hysteresis_control.nodes.live_view import LiveView  # foxglove only when asked

            # raw: this process takes every sample anyway, and the loop delivers it once for
            # the recorder and the viewer alike
            self._view = LiveView(context=self.context,
                                  parameter_overrides=[Parameter("source", value="raw")])

    def record(self, final: bool = False) -> int:
        """Take every message that has arrived and write it, in order.

        The order is that of receipt (``use_sim_time``: of publication, so that a message
        is paired with the ``/clock`` published before it even when DDS delivered one
        topic late, as it does for samples repaired after discovery). Messages from the
        last :data:`SETTLE_NS` wait for the next call: one of them may still be on its
        way into a subscription already emptied, so writing it would let an earlier one
        follow it. With ``use_sim_time`` a message also waits until a ``/clock`` published
        after it has arrived: until then the clock of its step may still be on its way.

        Parameters
        ----------
        final : bool
            Write every message taken (the publishers have stopped).

        Returns
        -------
        int
            Messages taken (written or waiting for the next call).
        """
        cutoff = time.time_ns() - SETTLE_NS
        batch, order = self._held, self._order
        taken = -len(batch)
        for (connection, clock), samples in zip(self._readers, self.intake.take()):
            batch += [(info[order], connection, data) for data, info in samples]
            if clock:
                for data, info in samples:
                    self._clocks.add(info[order], clock_ns(data))
        taken += len(batch)
        batch.sort(key=_ORDER_STAMP)
        if self._sim_time and not final:
            cutoff = min(cutoff, self._clocks.latest_published)
        ready = len(batch) if final else bisect_right(batch, cutoff, key=_ORDER_STAMP)
        records = self._sim_stamped(batch[:ready]) if self._sim_time else batch[:ready]
        self._bag.write_many(records)
        self.received += len(records)
        self._held = batch[ready:]
        if records and self._unflushed_since is None:
            self._unflushed_since = batch[0][0]
        since = self._unflushed_since
        if since is not None and time.time_ns() - since >= self._chunk_ns:
            self._bag.flush()
            self._unflushed_since = None
        return taken

    def _sim_stamped(self, batch: list[Record]) -> list[tuple[int, BagTopic, bytes]]:
        """The batch's recorded messages, each stamped with its step (see the module docstring)."""
        clocks, last, step, records = self._clocks, self._last_stamp, self._step_ns, []
        for published, topic, data in batch:
            if topic is None:
                continue
            if not clocks.covers(published):   # a recorder joining a running loop (a split)
                self.unknown_step += 1
                continue
            stamp = clocks.at(published)
            if step and topic.name.rsplit("/", 1)[-1] in AFTER_THE_STEP and topic.name in last:
                stamp = max(stamp, last[topic.name] + step)
            last[topic.name] = stamp
            records.append((stamp, topic, data))
        return records

    def poll(self) -> int:
        """Record what arrived (:meth:`record`), and forward it to the viewer with ``view``."""
        if self._view is not None:
            self._view.poll()
        return self.record()

    def finish(self) -> None:
        """Write what is still queued: take until the topics fall quiet (bounded)."""
        deadline = time.monotonic() + DRAIN_LIMIT_S
        while self.record() and time.monotonic() < deadline:
            time.sleep(DRAIN_IDLE_S)
        self.record(final=True)

    def close(self) -> None:
        """Close the bag, and stop the viewer with ``view`` (idempotent)."""
        if self._view is not None:
            self._view.close()
            self._view.destroy_node()
            self._view = None
        super().close()
        self._bag.close()
        self.get_logger().info(f"closed {self.path} after {self.received} messages")
        if self.unknown_step:
            self.get_logger().warning(f"{self.unknown_step} messages published before the first "
                                      "/clock this recorder received were left out: their step "
                                      "is unknown")


class ClockHistory:
    """Recent ``/clock`` samples by publication time: the simulated time at any recent instant.

    A message DDS delivers late (its recorder thread descheduled for a few ms) is taken in a
    later batch, after clocks published after it; stamping it with the latest clock put up to
    19 consecutive ``/y`` samples of a lock-step run on one time (seen in a 20-s bringup
    run). Looking the clock up by the message's own publication time stamps it right.

    Parameters
    ----------
    keep
        Samples kept (at 1 kHz, 20 s: more than a subscription's 10 000-sample queue holds).
    """

    def __init__(self, keep: int = 20_000) -> None:
        self._published: list[int] = []
        self._clock: list[int] = []
        self._keep = keep
        self._before_first = 0   # what a sim-time node's clock reads before the first /clock

    def covers(self, published_ns: int) -> bool:
        """Whether the step of a message published then is known: a clock published before it
        was received (a recorder started while the loop runs missed the earlier ones)."""
        return bool(self._published) and published_ns >= self._published[0]

    @property
    def latest_published(self) -> int:
        """Publication time of the latest ``/clock`` received (0 before the first): the
        clock of any message published before it is known."""
        return self._published[-1] if self._published else 0

    def add(self, published_ns: int, clock_ns: int) -> None:
        """Record that ``/clock`` read ``clock_ns`` from ``published_ns`` (wall time) on."""
        at = bisect_right(self._published, published_ns)
        self._published.insert(at, published_ns)
        self._clock.insert(at, clock_ns)
        if len(self._published) > 2 * self._keep:
            del self._published[:-self._keep], self._clock[:-self._keep]
            self._before_first = self._clock[0]

    def at(self, published_ns: int) -> int:
        """Simulated time (ns) when a message was published: the last clock published before
        it; before the first, 0 (as a sim-time node's clock reads), or the oldest kept clock
        once older ones were dropped."""
        i = bisect_right(self._published, published_ns) - 1
        return self._clock[i] if i >= 0 else self._before_first


def main(args: list[str] | None = None) -> int:
    """Console entry point: record until SIGINT/SIGTERM, then close the bag; exit status 2
    when the bag cannot be created or a parameter is invalid (:func:`run_batched`)."""
    # Its readers answer the writers' heartbeats after 50 ms, not at once: fewer wake-ups.
    os.environ.update(slow_acknack_environment())
    return run_batched(BagRecorder, args, (BagError, ValueError, ParameterException), __doc__)


if __name__ == "__main__":
    raise SystemExit(main())
