"""Executors and the spin helper every node of the loop uses.

The loop exchanges one ``std_msgs/msg/Float64`` per edge and step at 1 kHz
(ts = 1 ms, section 6.4), so per-message executor overhead, not DDS, sets the
speed of a lock-step run. rclpy's :class:`~rclpy.executors.SingleThreadedExecutor`
rebuilds a wait set, a generator and a :class:`~rclpy.task.Task` coroutine for
every callback; :class:`LeanExecutor` keeps rclpy's semantics for what the nodes
use (subscriptions, timers, services -- parameter services included --, clients,
guard conditions, waitables such as QoS event handlers, ``create_task``) but
reuses one wait set and calls plain callbacks directly.

Nodes spin through :func:`spin_node`::

    rclpy.init(args=argv)
    node = ActuatorPlant()
    spin_node(node, "lean", realtime_priority=50 if mode == "realtime" else None)

``benchmarks/bench_transport.py`` measures the kinds against each other.
"""

from __future__ import annotations

import gc
import inspect
import os
from contextlib import ExitStack
from threading import Event, Lock
from time import monotonic_ns
from typing import Any, Callable, Literal, Sequence

from rclpy.client import Client
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.event_handler import EventHandler
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.service import Service
from rclpy.subscription import Subscription
from rclpy.task import Task
from rclpy.waitable import NumberOfEntities, Waitable

ExecutorKind = Literal["lean", "default", "events"]
EXECUTOR_KINDS: tuple[ExecutorKind, ...] = ("lean", "default", "events")
SPIN_TIMEOUT = 0.1  # s; only bounds how late a stop request is noticed


class LeanExecutor(SingleThreadedExecutor):
    """rclpy's single-threaded executor, checking services and QoS events only now and then.

    Every node carries seven parameter services and every publisher and subscription
    QoS event handlers; rclpy's executor gathers, enters and adds each of them to the wait
    set of every wait, which cost more than the loop's own work (measured, see
    ``benchmarks/bench_transport.py``). Here services and
    :class:`~rclpy.event_handler.EventHandler` waitables join a wait at most once per
    ``slow_period``; everything else (subscriptions, timers, clients, guard conditions,
    other waitables, tasks, callback groups) is rclpy's own
    :meth:`~rclpy.executors.Executor.wait_for_ready_callbacks`, unchanged. A steady-clock
    timer on the first node added bounds an idle wait by ``slow_period``, so a
    ``set_parameters`` request is served within about ``slow_period``.

    Only public rclpy API is used: :meth:`~rclpy.executors.Executor.can_execute` decides
    which entities a wait gathers, :meth:`spin_once` is the base class's.

    Parameters
    ----------
    context
        The rclpy context, or ``None`` for the default context.
    slow_period
        Seconds, > 0: how often services and QoS event handlers are checked.
    """

    SLOW_ENTITIES = (Service, EventHandler)
    """Entity types gathered only once per ``slow_period``."""

    def __init__(self, *, context: Context | None = None, slow_period: float = 0.01) -> None:
        if not slow_period > 0:
            raise ValueError(f"slow_period={slow_period!r} must be > 0 s")
        super().__init__(context=context)
        self._slow_period = slow_period
        self._next_slow_ns = 0
        self._slow_due = True
        self._slow_gathered = False
        self._wake: tuple[Node, Timer] | None = None

    def add_node(self, node: Node) -> bool:
        """Add ``node``; the first one also carries the executor's ``slow_period`` wake-up timer."""
        added = super().add_node(node)
        if added and self._wake is None:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._wake = node, node.create_timer(self._slow_period, _no_work, clock=steady)
        return added

    def remove_node(self, node: Node) -> None:
        """Remove ``node`` (and the wake-up timer, if it carries it)."""
        if self._wake is not None and self._wake[0] is node:
            node.destroy_timer(self._wake[1])
            self._wake = None
        super().remove_node(node)

    def can_execute(self, entity: Any) -> bool:
        """rclpy's answer, but ``False`` for a slow entity between two slow periods."""
        if isinstance(entity, self.SLOW_ENTITIES):
            if not self._slow_due:
                return False
            self._slow_gathered = True
        return super().can_execute(entity)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait once (slow entities included when their period is due) and run one callback.

        Parameters
        ----------
        timeout_sec
            Seconds to wait; ``None`` or negative blocks, 0 polls.
        """
        if not self._slow_due and monotonic_ns() >= self._next_slow_ns:
            self._slow_due, self._slow_gathered = True, False
        super().spin_once(timeout_sec)
        if self._slow_due and self._slow_gathered:
            self._slow_due = False
            self._next_slow_ns = monotonic_ns() + int(self._slow_period * 1e9)


def _no_work() -> None:
    """Callback of the wake-up timer: its firing ends the wait, nothing more."""


def set_realtime_priority(priority: int, this_thread_only: bool = False) -> None:
    """Move every thread of this process (DDS threads included), or only the calling
    thread, to SCHED_FIFO.

    In real-time mode the loop's three processes share two cores with
    everything else on the machine; under SCHED_OTHER a busy neighbour delays
    a wake-up by milliseconds, under SCHED_FIFO the loop preempts it (measured
    in ``benchmarks/bench_transport.py``). The kernel's RT throttling
    (``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by default) still leaves
    the rest of the machine some time if a callback spins.

    Call it after the nodes are created so the DDS threads exist; threads
    started later inherit the policy from their creator.

    Parameters
    ----------
    priority
        SCHED_FIFO priority, 1 (lowest) to 99.
    this_thread_only
        Only the caller: the bag player's pacing thread, whose subscribers' deliveries
        stay with the DDS threads at normal priority.

    Raises
    ------
    PermissionError
        Without CAP_SYS_NICE (or an RLIMIT_RTPRIO that allows ``priority``).
    """
    if not 1 <= priority <= 99:
        raise ValueError(f"priority={priority!r} is outside [1, 99]")
    _set_scheduler(os.SCHED_FIFO, priority, this_thread_only)


def set_batch_scheduling() -> None:
    """Move every thread of this process (DDS threads included) to SCHED_BATCH.

    For a process that must keep up with the loop but should never delay it (the bag
    recorder). A SCHED_BATCH thread that wakes does not preempt the thread running on
    its CPU; it runs when that thread blocks, and takes whatever arrived meanwhile in one
    go. Beside the three-process real-time loop, the recorder's Fast DDS receive thread
    otherwise woke ~7 000 times a second for ~11 000 messages, and on this VM a wake-up
    costs more than the message (``benchmarks/bench_bag.py``). Unlike SCHED_IDLE, it
    keeps a normal share of a busy CPU, so a loaded machine cannot starve it into
    dropping samples. No privilege is needed.

    Call it after the nodes are created so the DDS threads exist; threads started later
    inherit the policy from their creator.
    """
    _set_scheduler(os.SCHED_BATCH, 0, this_thread_only=False)


def _set_scheduler(policy: int, priority: int, this_thread_only: bool) -> None:
    param = os.sched_param(priority)
    for tid in [0] if this_thread_only else os.listdir("/proc/self/task"):
        try:
            os.sched_setscheduler(int(tid), policy, param)
        except ProcessLookupError:   # a thread that ended after the listing
            pass


def make_executor(kind: ExecutorKind = "lean", *, context: Context | None = None) -> Executor:
    """Create an executor of the given kind.

    Parameters
    ----------
    kind
        ``"lean"`` (:class:`LeanExecutor`, the recommended one), ``"default"``
        (rclpy's :class:`~rclpy.executors.SingleThreadedExecutor`) or
        ``"events"`` (``rclpy.experimental.EventsExecutor``).
    context
        The rclpy context, or ``None`` for the default context.

    Returns
    -------
    Executor
        A new executor with no nodes.
    """
    if kind == "lean":
        return LeanExecutor(context=context)
    if kind == "default":
        return SingleThreadedExecutor(context=context)
    if kind == "events":
        return EventsExecutor(context=context)
    raise ValueError(f"executor_kind={kind!r} is not one of {EXECUTOR_KINDS}")


def freeze_startup_heap() -> None:
    """Move every object alive now (rclpy, numpy, numba, the nodes) out of the collector's reach.

    A full collection walks all tracked objects: about 118 000 in a loop node, 50–80 ms here
    (measured), a pause of 50–80 steps of a 1 kHz loop whenever Python decides to run one.
    Frozen, a full collection only walks what the loop allocated since: microseconds.
    """
    gc.collect()
    gc.freeze()


def spin_node(
    nodes: Node | Sequence[Node],
    executor_kind: ExecutorKind = "lean",
    *,
    realtime_priority: int | None = None,
    stop: Event | None = None,
) -> None:
    """Spin one node, or several composed on one executor, until shutdown.

    Returns when ``stop`` is set (between two callbacks: see
    :mod:`hysteresis_control.nodes.shutdown`) or the context is shut down; the
    nodes stay alive, so the caller can publish final reports, read their
    results and destroy them.

    Parameters
    ----------
    nodes
        A node or a sequence of nodes sharing one executor (composed mode).
    executor_kind
        See :func:`make_executor`.
    realtime_priority
        If given, :func:`set_realtime_priority` is applied first (recommended
        in real-time mode); without the privilege a warning is logged and the
        node spins under the normal scheduler.
    stop
        Event that ends the spin; tested after every wait, which never lasts
        longer than the LeanExecutor's slow period or ``SPIN_TIMEOUT``.
    """
    node_list = [nodes] if isinstance(nodes, Node) else list(nodes)
    if realtime_priority is not None:
        try:
            set_realtime_priority(realtime_priority)
        except PermissionError as error:
            node_list[0].get_logger().warning(f"SCHED_FIFO not granted, timing will suffer: {error}")
    executor = make_executor(executor_kind, context=node_list[0].context)
    for node in node_list:
        executor.add_node(node)
    freeze_startup_heap()
    stop = stop or Event()
    # rclpy 7.1.5's EventsExecutor.spin() never fires timers and burns a core (measured);
    # its spin_once() with a timeout works.
    timeout = None if executor_kind == "lean" else SPIN_TIMEOUT
    try:
        while executor.context.ok() and not stop.is_set():
            executor.spin_once(timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in node_list:
            executor.remove_node(node)
        executor.shutdown()
