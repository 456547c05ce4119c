"""The executors of the loop's processes, their scheduling, and the spin loop they all use.

The loop exchanges one ``std_msgs/msg/Float64`` per edge and step at 1 kHz (ts = 1 ms,
section 6.4), so per-callback executor overhead sets much of the speed of a lock-step run.
The nodes spin on rclpy's executors, through rclpy's public API only (kinds of
:func:`make_executor`):

``events`` (the nodes' ``auto``)
    ``rclpy.experimental.EventsExecutor``: the ready queue, timers and entity bookkeeping
    live in C++; by far the least CPU per callback here. In this rclpy its timers on ROS
    time with ``use_sim_time`` fire at wrong sim times (every loop timer runs on the steady
    clock, see :meth:`~hysteresis_control.nodes.base.LoopNode.create_timer`), it has no
    guard conditions (the composed loop's bus runs on tasks), and an exception in a task
    aborts the process (the bus re-raises from a timer).
``lean``
    :class:`LeanExecutor`: rclpy's :class:`~rclpy.executors.SingleThreadedExecutor` with
    the nodes' many services and QoS event handlers left out of most waits.
``default``
    :class:`~rclpy.executors.SingleThreadedExecutor`, rclpy's reference executor.

``benchmarks/bench_transport.py`` and ``docs/benchmarks.md`` compare them. Nodes spin
through :func:`spin_node`::

    rclpy.init(args=argv)
    node = ActuatorPlant()
    spin_node(node, "events", realtime_priority=50 if mode == "realtime" else None)
"""

from __future__ import annotations

import gc
import os
from collections.abc import Sequence
from threading import Event
from time import monotonic_ns
from typing import Any, Literal

from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.event_handler import EventHandler
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.service import Service
from rclpy.timer import Timer

__all__ = ["EXECUTOR_KINDS", "ExecutorKind", "LeanExecutor", "freeze_startup_heap", "make_executor",
           "set_batch_scheduling", "set_idle_scheduling", "set_realtime_priority", "spin_node"]

ExecutorKind = Literal["events", "lean", "default"]
EXECUTOR_KINDS: tuple[ExecutorKind, ...] = ("events", "lean", "default")
SPIN_TIMEOUT = 0.1
"""Seconds one wait may last: only bounds how late a stop request is noticed."""


class LeanExecutor(SingleThreadedExecutor):
    """rclpy's single-threaded executor, checking services and QoS events only now and then.

    Every node carries seven parameter services and every publisher and subscription its
    QoS event handlers; rclpy's executor gathers, enters and adds each of them to the wait
    set of every wait. Here services and :class:`~rclpy.event_handler.EventHandler`
    waitables join a wait at most once per ``slow_period``; everything else (subscriptions,
    timers, clients, guard conditions, other waitables, tasks, callback groups) is rclpy's
    own :meth:`~rclpy.executors.Executor.wait_for_ready_callbacks`, unchanged. A
    steady-clock timer on the first node added ends an idle wait after ``slow_period``, so
    a ``set_parameters`` request is served within about ``slow_period``.

    Only public rclpy API is used: :meth:`can_execute` decides which entities a wait
    gathers; :meth:`spin_once` is the base class's.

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
        """Add ``node``; the first one also carries the ``slow_period`` wake-up timer."""
        added = super().add_node(node)
        if added and self._wake is None:
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._wake = node, node.create_timer(self._slow_period, _no_work, clock=steady)
        return added

    def remove_node(self, node: Node) -> None:
        """Remove ``node``, and the wake-up timer if it carries it."""
        if self._wake is not None and self._wake[0] is node:
            node.destroy_timer(self._wake[1])
            self._wake = None
        super().remove_node(node)

    def can_execute(self, entity: Any) -> bool:
        """rclpy's answer, but ``False`` for a slow entity until its period is due."""
        if isinstance(entity, self.SLOW_ENTITIES):
            if not self._slow_due:
                return False
            self._slow_gathered = True
        return super().can_execute(entity)

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait once (with the slow entities when their period is due) and run one callback.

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


def set_idle_scheduling() -> None:
    """Move every thread of this process (DDS threads included) to SCHED_IDLE.

    For a process that may lose samples but must never take CPU time from the loop (the
    live view): its threads run only when a CPU has nothing else to run. Unlike SCHED_BATCH,
    a busy machine can starve it. No privilege is needed; call it as
    :func:`set_batch_scheduling`.
    """
    _set_scheduler(os.SCHED_IDLE, 0, this_thread_only=False)


def _set_scheduler(policy: int, priority: int, this_thread_only: bool) -> None:
    param = os.sched_param(priority)
    for tid in [0] if this_thread_only else os.listdir("/proc/self/task"):
        try:
            os.sched_setscheduler(int(tid), policy, param)
        except ProcessLookupError:   # a thread that ended after the listing
            pass


def make_executor(kind: ExecutorKind = "events", *, context: Context | None = None) -> Executor:
    """Create an executor of the given kind.

    Parameters
    ----------
    kind
        ``"events"`` (``rclpy.experimental.EventsExecutor``), ``"lean"``
        (:class:`LeanExecutor`) or ``"default"`` (rclpy's
        :class:`~rclpy.executors.SingleThreadedExecutor`).
    context
        The rclpy context, or ``None`` for the default context.

    Returns
    -------
    Executor
        A new executor with no nodes.
    """
    if kind == "events":
        return EventsExecutor(context=context)
    if kind == "lean":
        return LeanExecutor(context=context)
    if kind == "default":
        return SingleThreadedExecutor(context=context)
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
    executor_kind: ExecutorKind = "events",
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
        Event that ends the spin; tested after every wait, which never lasts longer
        than ``SPIN_TIMEOUT`` (or the :class:`LeanExecutor`'s ``slow_period``).
    """
    node_list = [nodes] if isinstance(nodes, Node) else list(nodes)
    if realtime_priority is not None:
        try:
            set_realtime_priority(realtime_priority)
        except PermissionError as error:
            node_list[0].get_logger().warning(
                f"SCHED_FIFO not granted, timing will suffer: {error}")
    executor = make_executor(executor_kind, context=node_list[0].context)
    for node in node_list:
        executor.add_node(node)
    freeze_startup_heap()
    stop = stop or Event()
    # rclpy 7.1's EventsExecutor.spin() never fires timers and burns a core (measured);
    # its spin_once() with a timeout works. A timeout costs rclpy's wait-set executors a timer
    # per wait; the LeanExecutor's own wake-up timer bounds its waits.
    timeout = None if isinstance(executor, LeanExecutor) else SPIN_TIMEOUT
    try:
        while executor.context.ok() and not stop.is_set():
            executor.spin_once(timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in node_list:
            executor.remove_node(node)
        executor.shutdown()
