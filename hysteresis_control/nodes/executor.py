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


class LeanExecutor(Executor):
    """Single-threaded executor that waits on one reused rcl wait set.

    Differences from :class:`~rclpy.executors.SingleThreadedExecutor`; they
    change when a callback runs, never what it receives:

    * The entity lists and the wait set are rebuilt only when the executor is
      woken (a node or entity was added or removed, or a task was created),
      not on every wait.
    * Every ready entity of one wait is served before the next wait, in the
      order timers, subscriptions, clients, guard conditions, waitables,
      services, QoS event handlers; one message is taken per ready
      subscription and wait.
    * Services (parameter services included) and QoS event handlers are
      "slow" entities: they join the wait set at most once per
      ``slow_period``, and a wait without them never blocks longer than
      that, so a ``set_parameters`` request is served within ``slow_period``
      (and an idle executor wakes once per ``slow_period``).
      Every publisher and subscription of a node carries two QoS event
      handlers and every node seven services; polling them on every wait
      cost more than the loop's own work (measured, see
      ``benchmarks/bench_transport.py``).
    * Plain (non-``async``) callbacks are called directly; a callback that
      returns a coroutine, a waitable's ``execute`` and ``create_task`` work
      run as :class:`~rclpy.task.Task` objects, resumed on every spin.
    * Callback groups are not consulted: with one thread every callback is
      already mutually exclusive with every other.

    Parameters
    ----------
    context
        The rclpy context, or ``None`` for the default context.
    slow_period
        Seconds, > 0: how often services and QoS event handlers are checked.
    """

    def __init__(self, *, context: Context | None = None, slow_period: float = 0.01) -> None:
        if not slow_period > 0:
            raise ValueError(f"slow_period={slow_period!r} must be > 0 s")
        super().__init__(context=context)
        self._slow_period_ns = int(slow_period * 1e9)
        self._next_slow_ns = 0
        self._entities: ExitStack | None = None
        self._wait_set: Any = None
        self._sub_handles: list[Any] = []
        self._timer_handles: list[Any] = []
        self._client_handles: list[Any] = []
        self._guard_handles: list[Any] = []
        self._service_handles: list[Any] = []
        self._waitables: list[Waitable] = []
        self._event_handlers: list[EventHandler] = []
        self._by_pointer: dict[int, Any] = {}
        self._needs_rebuild = True
        self._spin_lock = Lock()

    def wake(self) -> None:
        """Rebuild the wait set before the next wait (entities changed)."""
        self._needs_rebuild = True
        super().wake()

    def create_task(self, callback: Callable[..., Any], *args: Any, **kwargs: Any) -> Task:
        """Schedule ``callback`` (function or coroutine) to run while spinning."""
        self._needs_rebuild = True
        return super().create_task(callback, *args, **kwargs)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        """Stop spinning and release the entity handles held by the wait set.

        Safe to call from another thread while :meth:`spin` runs: the handles
        (the executor's own guard conditions included) stay held, so their
        destruction is deferred, until the spinning thread has left the wait.
        """
        done = super().shutdown(timeout_sec)
        with self._spin_lock:
            self._release()
        return done

    def spin(self) -> None:
        """Execute callbacks until the executor or its context is shut down."""
        while self._context.ok() and not self._is_shutdown:
            self.spin_once()

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait once and serve every entity that became ready.

        Parameters
        ----------
        timeout_sec
            Seconds to wait; ``None`` or negative blocks, 0 polls.
        """
        with self._spin_lock:
            self._spin_once_locked(timeout_sec)

    def _spin_once_locked(self, timeout_sec: float | None) -> None:
        if self._is_shutdown or not self._context.ok():
            return
        self._run_tasks()
        if self._needs_rebuild:
            self._rebuild()
        wait_set = self._wait_set
        wait_set.clear_entities()
        add = wait_set.add_subscription
        for handle in self._sub_handles:
            add(handle)
        add = wait_set.add_timer
        for handle in self._timer_handles:
            add(handle)
        add = wait_set.add_client
        for handle in self._client_handles:
            add(handle)
        add = wait_set.add_guard_condition
        for handle in self._guard_handles:
            add(handle)
        for waitable in self._waitables:
            waitable.add_to_wait_set(wait_set)
        timeout_nsec = -1 if timeout_sec is None or timeout_sec < 0 else int(timeout_sec * 1e9)
        now = monotonic_ns()
        slow = now >= self._next_slow_ns
        if slow:
            self._next_slow_ns = now + self._slow_period_ns
            add = wait_set.add_service
            for handle in self._service_handles:
                add(handle)
            for handler in self._event_handlers:
                handler.add_to_wait_set(wait_set)
        else:
            until_slow = self._next_slow_ns - now
            timeout_nsec = until_slow if timeout_nsec < 0 else min(timeout_nsec, until_slow)
        wait_set.wait(timeout_nsec)
        if self._is_shutdown or not self._context.ok():
            return
        self._serve(wait_set, slow)

    def _serve(self, wait_set: Any, slow: bool) -> None:
        by_pointer = self._by_pointer
        for pointer in wait_set.get_ready_entities("timer"):
            tmr = by_pointer[pointer]
            # A timer may shut the context down (a finished run): the rest of this wait's
            # entities are then invalid (an RCLError in get_subscription_count, seen in CI).
            if not self._context.ok():
                return
            # rcl reports cancelled timers as ready; the default executor checks too.
            if tmr.handle.is_timer_ready():
                tmr.handle.call_timer()
                self._call(tmr.callback)
        if not self._context.ok():
            return
        for pointer in wait_set.get_ready_entities("subscription"):
            sub = by_pointer[pointer]
            taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is not None:
                if sub._callback_type is Subscription.CallbackType.MessageOnly:
                    self._call(sub.callback, taken[0])
                else:
                    self._call(sub.callback, *taken)
        for pointer in wait_set.get_ready_entities("client"):
            self._serve_client(by_pointer[pointer])
        for pointer in wait_set.get_ready_entities("guard_condition"):
            gc = by_pointer[pointer]
            if gc.callback is not None:
                self._call(gc.callback)
        for waitable in self._waitables:
            if waitable.is_ready(wait_set):
                self._start_task(Task(waitable.execute, (waitable.take_data(),), executor=self))
        if slow:
            for pointer in wait_set.get_ready_entities("service"):
                self._serve_service(by_pointer[pointer])
            for handler in self._event_handlers:
                if handler.is_ready(wait_set):
                    self._start_task(Task(handler.execute, (handler.take_data(),), executor=self))

    def _serve_service(self, srv: Service) -> None:
        request, header = srv.handle.service_take_request(srv.srv_type.Request)
        if header is None:
            return
        response = srv.callback(request, srv.srv_type.Response())
        if inspect.iscoroutine(response):
            raise TypeError(f"LeanExecutor: async service callbacks are not supported ({srv.srv_name})")
        srv.send_response(response, header)

    def _serve_client(self, cli: Client) -> None:
        header, response = cli.handle.take_response(cli.srv_type.Response)
        if header is None:
            return
        try:
            future = cli.get_pending_request(header.request_id.sequence_number)
        except KeyError:
            return  # the request was cancelled
        future._set_executor(self)
        future.set_result(response)

    def _call(self, callback: Callable[..., Any], *args: Any) -> None:
        result = callback(*args)
        if inspect.iscoroutine(result):
            self._start_task(Task(result, executor=self))

    def _start_task(self, task: Task) -> None:
        task()
        if not task.done():
            with self._tasks_lock:
                self._tasks.append((task, None, None))
        elif task.exception() is not None:
            raise task.exception()

    def _run_tasks(self) -> None:
        if not self._tasks:
            return
        with self._tasks_lock:
            tasks = [entry[0] for entry in self._tasks]
        for task in tasks:
            task()
        with self._tasks_lock:
            self._tasks = [entry for entry in self._tasks if not entry[0].done()]
        for task in tasks:
            if task.done() and task.exception() is not None:
                raise task.exception()

    def _rebuild(self) -> None:
        self._needs_rebuild = False
        self._release()
        nodes = self.get_nodes()
        subscriptions = [s for n in nodes for s in n.subscriptions]
        timers = [t for n in nodes for t in n.timers]
        clients = [c for n in nodes for c in n.clients]
        guards = [g for n in nodes for g in n.guards] + [self._guard, self._sigint_gc]
        services = [s for n in nodes for s in n.services]
        waitables = [w for n in nodes for w in n.waitables]
        self._waitables = [w for w in waitables if not isinstance(w, EventHandler)]
        self._event_handlers = [w for w in waitables if isinstance(w, EventHandler)]
        entities = (*subscriptions, *timers, *clients, *guards, *services)
        # Holding every handle for the life of the wait set lets another thread
        # destroy an entity safely: rclpy defers the destruction until release,
        # which happens on the wake() that destroy_*() sends.
        self._entities = ExitStack()
        for entity in entities:
            self._entities.enter_context(entity.handle)
        counts = NumberOfEntities(
            len(subscriptions), len(guards), len(timers), len(clients), len(services))
        for waitable in waitables:
            self._entities.enter_context(waitable)
            counts += waitable.get_num_entities()
        self._entities.enter_context(self._context.handle)
        self._wait_set = _rclpy.WaitSet(
            counts.num_subscriptions, counts.num_guard_conditions, counts.num_timers,
            counts.num_clients, counts.num_services, counts.num_events, self._context.handle)
        self._sub_handles = [s.handle for s in subscriptions]
        self._timer_handles = [t.handle for t in timers]
        self._client_handles = [c.handle for c in clients]
        self._guard_handles = [g.handle for g in guards]
        self._service_handles = [s.handle for s in services]
        self._by_pointer = {e.handle.pointer: e for e in entities}

    def _release(self) -> None:
        if self._entities is not None:
            self._entities.close()
            self._entities = None
            self._wait_set = None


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
