"""Raw samples of many topics, taken in batches through rclpy's public API.

The recorder and the live view listen to every loop topic at 1 kHz and must not slow the
loop: a wake-up per sample in their process costs the loop CPU it needs. So their
subscriptions (``raw=True``: the CDR bytes DDS delivered, never deserialized) run on an
``rclpy.experimental.EventsExecutor`` that is spun only every poll period: between two
polls the middleware's receive thread merely queues an event per sample, and
:meth:`RawIntake.take` runs every queued callback in one go (a zero-timeout
:meth:`~rclpy.executors.Executor.spin_until_future_complete` returns once the queue is
empty). The executor serves the node's parameter services on the way.
:class:`BatchedNode` is such a node, :func:`run_batched` its executable's main loop, on
:func:`run_node`, which ``bag_player`` shares.

Each sample comes with rclpy's message info, whose ``source_timestamp`` (publication) and
``received_timestamp`` (receipt by DDS) stamp it as if it had been handled the moment it
arrived, so batching moves no stamp.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from inspect import Parameter, Signature
from typing import Any, Literal, TypeVar

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from hysteresis_control.nodes.executor import (
    freeze_startup_heap,
    set_batch_scheduling,
    set_idle_scheduling,
)
from hysteresis_control.nodes.shutdown import stop_on_signals
from hysteresis_control.nodes.usage import help_requested, help_text
from hysteresis_control.topics import message_class

__all__ = ["POLL_PERIOD_S", "BatchedNode", "RawIntake", "Received", "run_batched", "run_node"]

N = TypeVar("N", bound=Node)

POLL_PERIOD_S = 0.02
"""How often a :class:`BatchedNode` takes its samples (and serves its parameter services):
each poll is a wake-up; fewer polls mean fewer, bigger batches."""

Received = tuple[bytes, dict[str, int]]
"""One sample: its CDR bytes and rclpy's message info (``source_timestamp``,
``received_timestamp``, … in ns)."""


class _Inbox:
    """Subscription callback keeping every sample with its message info, in arrival order.

    rclpy passes the message info to a callback that takes two arguments (it reads the
    callback's signature); the EventsExecutor of rclpy 7.1 (Jazzy) then calls it with the
    (message, info) pair as one argument, rclpy's own executors with two. Both are taken.
    """

    __signature__ = Signature([Parameter("message", Parameter.POSITIONAL_ONLY),
                               Parameter("info", Parameter.POSITIONAL_ONLY)])
    __slots__ = ("samples",)

    def __init__(self) -> None:
        self.samples: list[Received] = []

    def __call__(self, *received: Any) -> None:
        self.samples.append(received if len(received) == 2 else received[0])


class RawIntake:
    """The raw subscriptions of one node, taken in batches.

    Parameters
    ----------
    node : rclpy.node.Node
        Node the subscriptions belong to; its services are served by :meth:`take` too.
    """

    def __init__(self, node: Node) -> None:
        self._node = node
        self._inboxes: list[_Inbox] = []
        self._executor: EventsExecutor | None = EventsExecutor(context=node.context)
        self._executor.add_node(node)

    def subscribe(self, topic: str, msgtype: str, qos: QoSProfile) -> int:
        """Subscribe to ``topic`` raw.

        Parameters
        ----------
        topic : str
            Topic name (resolved in the node's namespace).
        msgtype : str
            ROS type name, e.g. ``std_msgs/msg/Float64``.
        qos : rclpy.qos.QoSProfile
            The subscription's QoS.

        Returns
        -------
        int
            Index of the topic's samples in what :meth:`take` returns.
        """
        inbox = _Inbox()
        self._node.create_subscription(message_class(msgtype), topic, inbox, qos, raw=True)
        self._inboxes.append(inbox)
        return len(self._inboxes) - 1

    def take(self) -> list[list[Received]]:
        """Every sample that arrived since the last call, per subscription, in arrival order.

        Returns
        -------
        list of list of Received
            One list per subscription, in the order they were subscribed.
        """
        self._executor.spin_until_future_complete(Future(), timeout_sec=0.0)
        taken = []
        for inbox in self._inboxes:
            taken.append(inbox.samples)
            inbox.samples = []
        return taken

    def close(self) -> None:
        """Stop serving the node (idempotent; the subscriptions live as long as the node)."""
        if self._executor is not None:
            self._executor.remove_node(self._node)
            self._executor.shutdown()
            self._executor = None


class BatchedNode(Node):
    """A node that listens raw and handles what arrived every :data:`POLL_PERIOD_S`.

    Subclasses subscribe through :attr:`intake` and implement :meth:`poll`; :func:`run_batched`
    runs them as an executable.

    Parameters
    ----------
    name : str
        Node name.
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).
    """

    NAME: str
    """Node name (and executable name in messages)."""
    scheduling: Literal["batch", "idle", "normal"] = "batch"
    """Where :func:`run_batched` moves every thread of the process: SCHED_BATCH (keeps up with
    the loop without preempting it), SCHED_IDLE (only CPU time nothing else wants; may lose
    samples), or normal scheduling."""

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.intake = RawIntake(self)

    def poll(self) -> object:
        """Take and handle one batch (:meth:`RawIntake.take`)."""
        raise NotImplementedError

    def finish(self) -> None:
        """After a stop signal: handle what is still queued (by default, one last poll)."""
        self.poll()

    def close(self) -> None:
        """Release what the node holds besides its ROS entities (idempotent)."""
        self.intake.close()


def run_batched(make_node: type[BatchedNode], args: list[str] | None,
                errors: tuple[type[Exception], ...], usage: str) -> int:
    """Run a :class:`BatchedNode` until SIGINT or SIGTERM, polling it every :data:`POLL_PERIOD_S`
    (the console entry point of such a node; ``--help`` prints ``usage`` instead).

    Not rclpy's signal handlers: they would shut the context down at once, and samples
    already queued in the subscriptions could no longer be taken by :meth:`BatchedNode.finish`.
    Every thread of the process, DDS's included, runs under the node's
    :attr:`BatchedNode.scheduling` (:func:`~hysteresis_control.nodes.executor.set_batch_scheduling`,
    :func:`~hysteresis_control.nodes.executor.set_idle_scheduling`).

    Parameters
    ----------
    make_node : type
        The node's class, created after ``rclpy.init``; its ``NAME`` names the node in errors
        and in ``--help``.
    args : list of str or None
        Command line (``--ros-args …``); default ``sys.argv``.
    errors : tuple of exception types
        Errors that end the run with exit code 2 and their message (a bad parameter, …).
    usage : str
        What ``--help`` prints before the node's parameter table (the module docstring).

    Returns
    -------
    int
        0 on a clean stop or after ``--help``, 2 on one of ``errors``.
    """
    if help_requested(args):
        print(help_text(usage, [make_node.NAME]))
        return 0

    def serve(node: BatchedNode, stop: threading.Event) -> int:
        try:
            if node.scheduling == "batch":
                set_batch_scheduling()
            elif node.scheduling == "idle":
                set_idle_scheduling()
            freeze_startup_heap()
            while not stop.wait(POLL_PERIOD_S):
                node.poll()
            node.finish()
            return 0
        finally:
            node.close()
    return run_node(make_node, serve, args, errors, f"{make_node.NAME}: ")


def run_node(make_node: Callable[[], N], serve: Callable[[N, threading.Event], int],
             args: list[str] | None, errors: tuple[type[Exception], ...],
             prefix: str = "") -> int:
    """The body of a node executable: ``serve(make_node(), stop)`` between ``rclpy.init``
    (without rclpy's signal handlers) and ``rclpy.try_shutdown``.

    SIGINT or SIGTERM sets ``stop`` (:func:`~hysteresis_control.nodes.shutdown.stop_on_signals`),
    for ``serve`` to finish what it has taken; a second signal interrupts it. The node is
    destroyed however ``serve`` ends.

    Parameters
    ----------
    make_node : callable
        Creates the node, after ``rclpy.init``.
    serve : callable
        Runs it; returns the exit code.
    args : list of str or None
        Command line (``--ros-args …``); default ``sys.argv``.
    errors : tuple of exception types
        Errors that end the run with exit code 2 and ``prefix`` + ``error: message`` on stderr.
    prefix : str
        What the error line starts with (e.g. the node's name and ``": "``).

    Returns
    -------
    int
        What ``serve`` returned, 0 after a second signal, 2 on one of ``errors``.
    """
    with stop_on_signals() as stop:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = None
        try:
            node = make_node()
            return serve(node, stop)
        except errors as exc:
            print(f"{prefix}error: {exc}", file=sys.stderr)
            return 2
        except (KeyboardInterrupt, ExternalShutdownException):   # a second signal
            return 0
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
