"""``bag_recorder``: record loop topics to a rosbag2 MCAP bag, exactly as received.

Subscriptions are ``raw=True``: rclpy hands over the CDR bytes, which go to the bag
unchanged (no deserialization). Messages are stamped with the node clock at receipt, so
``use_sim_time:=true`` gives ``/clock`` stamps like ``ros2 bag record --use-sim-time``.

Parameters
----------
topics : string[]
    Topics to record (relative names resolve in the node's namespace). Default: the
    loop topics, ``u_applied`` (real time), ``loop_stats`` and ``/clock`` (lock-step). Quote names on the command line
    (``-p "topics:=['y','u']"``): YAML reads a bare ``y`` as ``true``.
output_dir : string
    Parent folder of the bag (default ``bags``).
run_name : string
    Bag folder name (default ``run_<date>_<time>``); an existing bag is never overwritten.
metadata_json : string
    JSON object describing the run (mode, config file, every node's parameters, …),
    stored in the bag's ``custom_data`` and ``/run_info``.
executor : string
    ``events`` (default: rclpy's experimental EventsExecutor) or ``single_threaded``.
    Measured in benchmarks/bench_bag.py at 9 topics × 1 kHz on a loaded 2-core machine:
    events kept all 45 000 messages at ~39 % of a core; single_threaded took ~47 % and
    fell so far behind that keep-last queues overflowed (22 251 of 45 000 recorded).

On SIGINT or SIGTERM the recorder stops waiting for new work, drains what is already
queued in its subscriptions, then closes the bag (metadata.yaml + MCAP summary).
QoS: reliable, volatile, keep-last 10 000 (see :mod:`hysteresis_control.bag.qos`).
"""

from __future__ import annotations

import importlib
import json
import sys
import time
from functools import partial
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rosbags.interfaces import Connection, Qos, QosDurability

from hysteresis_control.bag.errors import BagError
from hysteresis_control.bag.msgtypes import APPLIED_TOPIC, CLOCK_TOPIC, LOOP_STATS_TOPIC, LOOP_TOPICS, topic_type
from hysteresis_control.bag.qos import LATCHED_QOS, LOOP_QOS
from hysteresis_control.bag.writer import BagWriter, default_bag_path
from hysteresis_control.nodes.executor import freeze_startup_heap
from hysteresis_control.nodes.shutdown import stop_on_signals

__all__ = ["BagRecorder", "DEFAULT_TOPICS", "main", "message_class", "rclpy_qos"]

DEFAULT_TOPICS = (*LOOP_TOPICS, APPLIED_TOPIC, LOOP_STATS_TOPIC, CLOCK_TOPIC)
DRAIN_IDLE_S = 0.05
"""After a stop signal, the bag closes once no message arrived for this long…"""
DRAIN_LIMIT_S = 2.0
"""…or after this long, if publishers are still running."""


def message_class(msgtype: str) -> type:
    """Python class of a ROS message type name such as ``std_msgs/msg/Float64``."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def rclpy_qos(qos: Qos) -> QoSProfile:
    """rclpy profile equal to a recorded (rosbags) reliable keep-last profile."""
    durable = qos.durability == QosDurability.TRANSIENT_LOCAL
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=qos.depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if durable else DurabilityPolicy.VOLATILE,
    )


class BagRecorder(Node):
    """Node writing every message of its topics to one bag.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("bag_recorder", **kwargs)
        topics = self.declare_parameter("topics", list(DEFAULT_TOPICS)).value
        output_dir = self.declare_parameter("output_dir", "bags").value
        run_name = self.declare_parameter("run_name", "").value
        metadata = json.loads(self.declare_parameter("metadata_json", "{}").value)
        self.executor_kind = self.declare_parameter("executor", "events").value
        resolved = [self.resolve_topic_name(topic) for topic in topics]
        metadata.setdefault("recorder", {"topics": resolved, "namespace": self.get_namespace()})
        self.path = default_bag_path(run_name or None, Path(output_dir))
        self.received = 0
        self._clock = self.get_clock()
        # Without sim time, ROS time is the system clock: time.time_ns reads it without
        # building an rclpy Time per message (a tenth of the recorder's Python time, measured).
        sim_time = self.get_parameter("use_sim_time").value
        self._stamp = (lambda: self._clock.now().nanoseconds) if sim_time else time.time_ns
        # /run_info is stamped with the start of the recording, so the bag's time span is the run's.
        self._bag = BagWriter(self.path, metadata, metadata.get("ts"),
                              start_ns=self._clock.now().nanoseconds).__enter__()
        for topic in resolved:
            msgtype = topic_type(topic)
            qos = LATCHED_QOS if msgtype.endswith("/String") else LOOP_QOS
            connection = self._bag.add_topic(topic, msgtype, qos)
            self.create_subscription(
                message_class(msgtype), topic, partial(self._on_message, connection), rclpy_qos(qos), raw=True
            )
        self.get_logger().info(f"recording {len(resolved)} topics to {self.path}")

    def _on_message(self, connection: Connection, data: bytes) -> None:
        self._bag.write(connection, self._stamp(), data)
        self.received += 1

    def drain(self, executor: Executor) -> None:
        """Write what is still queued: spin until the topics fall quiet (bounded).

        Parameters
        ----------
        executor : rclpy.executors.Executor
            The executor this node is spun by.
        """
        deadline = time.monotonic() + DRAIN_LIMIT_S
        never = Future()
        while time.monotonic() < deadline:
            before = self.received
            executor.spin_until_future_complete(never, timeout_sec=DRAIN_IDLE_S)
            if self.received == before:
                return

    def close(self) -> None:
        """Close the bag (idempotent)."""
        self._bag.close()
        self.get_logger().info(f"closed {self.path} after {self.received} messages")


def _make_executor(kind: str) -> Executor:
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind == "single_threaded":
        return SingleThreadedExecutor()
    raise ValueError(f"executor must be 'single_threaded' or 'events', not {kind!r}")


def main(args: list[str] | None = None) -> int:
    """Console entry point: record until SIGINT/SIGTERM, then close the bag.

    Parameters
    ----------
    args : list of str, optional
        Command line (``--ros-args …``); default ``sys.argv``.

    Returns
    -------
    int
        0 on a clean stop, 2 when the bag cannot be created or a parameter is invalid.
    """
    # Not rclpy's handlers: they would shut the context down at once, and messages already
    # queued in the subscriptions could no longer be taken.
    with stop_on_signals() as stop:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = None
        try:
            node = BagRecorder()
            executor = _make_executor(node.executor_kind)
            executor.add_node(node)
            freeze_startup_heap()
            never = Future()
            while not stop.is_set():
                # Many messages per call (spin_once returns after each one, and the loop around
                # it cost Python time per message), bounded so the signal handler gets to run.
                executor.spin_until_future_complete(never, timeout_sec=0.1)
            node.drain(executor)
            return 0
        except (BagError, ValueError) as exc:
            print(f"bag_recorder: error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:   # a second signal: close what is written
            return 0
        finally:
            if node is not None:
                node.close()
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
