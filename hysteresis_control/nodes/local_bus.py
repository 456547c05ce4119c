"""In-process delivery of the loop's edges between composed nodes.

Three nodes composed in one process still hand every sample to Fast DDS and take it back
(writer history, shared-memory segment, reader history, a wake-up of the executor): three
such hops per step set the composed loop's speed. The bus hands a loop edge's CDR bytes
straight to the subscribing node's callback, in publication order, and DDS still carries
the sample to every other listener (a recorder, a viewer), so the graph looks the same from
outside.

Delivery runs as an executor task (:meth:`~rclpy.executors.Executor.create_task`, on every
rclpy executor): ``post`` queues the sample and, if the queue was empty, schedules a delivery,
which hands out queued samples — including those the callbacks publish in turn — for at most
``budget_s``, then schedules the next and yields, so the nodes' timers and parameter services
are served in between even though a lock-step loop never stops publishing.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from time import perf_counter
from typing import Any

from rclpy.node import Node
from rclpy.timer import Timer

__all__ = ["LocalBus", "LoopPublisher"]


class LocalBus:
    """Topic name → in-process subscribers, and the queue between them.

    Parameters
    ----------
    budget_s : float
        Longest run of deliveries before the executor gets control back.
    """

    def __init__(self, budget_s: float = 2e-3) -> None:
        self._subscribers: dict[str, list[tuple[str, Callable[[bytes], None]]]] = {}
        self._queue: deque[tuple[Callable[[bytes], None], bytes]] = deque()
        self._node: Node | None = None
        self._delivering = False
        self._reraise: Timer | None = None
        self.budget_s = budget_s

    def attach(self, node: Node) -> None:
        """Give the bus a node whose executor runs the deliveries (the first attached node)."""
        if self._node is None:
            self._node = node

    def subscribe(self, topic: str, node_name: str, callback: Callable[[bytes], None]) -> None:
        """Deliver every sample posted on ``topic`` (fully qualified) to ``callback``."""
        self._subscribers.setdefault(topic, []).append((node_name, callback))

    def subscribers(self, topic: str) -> list[str]:
        """Names of the nodes subscribed to ``topic`` on the bus."""
        return [name for name, _ in self._subscribers.get(topic, ())]

    def post(self, topic: str, data: bytes) -> None:
        """Queue ``data`` for the subscribers of ``topic``; schedule a delivery unless one is
        pending or running."""
        subscribers = self._subscribers.get(topic)
        if not subscribers:
            return
        idle = not self._queue and not self._delivering
        self._queue.extend((callback, data) for _, callback in subscribers)
        if idle:
            self._node.executor.create_task(self._deliver)

    def _deliver(self) -> None:
        queue, deadline = self._queue, perf_counter() + self.budget_s
        self._delivering = True
        try:
            while queue:
                callback, data = queue.popleft()
                callback(data)
                if perf_counter() > deadline:
                    if queue:
                        self._node.executor.create_task(self._deliver)
                    return
        except Exception as exc:
            # rclpy's EventsExecutor aborts the process on an exception in a task: raise it
            # from a timer callback instead, where every executor hands it to spin_once().
            queue.clear()
            self._raise_soon(exc)
        finally:
            self._delivering = False

    def _raise_soon(self, exc: Exception) -> None:
        def reraise() -> None:
            self._reraise.cancel()
            raise exc

        self._reraise = self._node.create_timer(0.0, reraise)


class LoopPublisher:
    """A loop edge's publisher in a composed process: the bus for the local subscribers,
    DDS for everyone else (only when someone else listens). Other attributes are those of
    the wrapped rclpy publisher."""

    def __init__(self, publisher: Any, bus: LocalBus, topic: str) -> None:
        self._publisher, self._bus, self.topic = publisher, bus, topic
        self._dds_publish, self._dds_count = publisher.publish, publisher.get_subscription_count

    def publish(self, data: bytes) -> None:
        self._bus.post(self.topic, data)
        if self._dds_count():
            self._dds_publish(data)

    def get_subscription_count(self) -> int:
        """Matched DDS subscriptions plus the bus's subscribers."""
        return self._dds_count() + len(self._bus.subscribers(self.topic))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._publisher, name)
