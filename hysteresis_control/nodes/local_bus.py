"""In-process delivery of the loop's edges between composed nodes.

Three nodes composed in one process still hand every sample to Fast DDS and take it back
(writer history, shared-memory segment, reader history, a wake-up of the executor): three
such hops per step set the composed loop's speed. The bus hands a loop edge's CDR bytes
straight to the subscribing node's callback, in publication order, and DDS still carries
the sample to every other listener (a recorder, a viewer), so the graph looks the same from
outside.

Delivery runs from a guard condition: ``post`` queues the sample and wakes the executor, and
the guard's callback delivers queued samples — including those the callbacks publish in turn
— for at most ``budget_s``, then yields, so the nodes' timers and parameter services are
served in between even though a lock-step loop never stops publishing.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from time import perf_counter
from typing import Any

from rclpy.node import Node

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
        self._guard: Any = None
        self.budget_s = budget_s

    def attach(self, node: Node) -> None:
        """Give the bus a node to own its guard condition (the first attached node)."""
        if self._guard is None:
            self._guard = node.create_guard_condition(self._deliver)

    def subscribe(self, topic: str, node_name: str, callback: Callable[[bytes], None]) -> None:
        """Deliver every sample posted on ``topic`` (fully qualified) to ``callback``."""
        self._subscribers.setdefault(topic, []).append((node_name, callback))

    def subscribers(self, topic: str) -> list[str]:
        """Names of the nodes subscribed to ``topic`` on the bus."""
        return [name for name, _ in self._subscribers.get(topic, ())]

    def post(self, topic: str, data: bytes) -> None:
        """Queue ``data`` for the subscribers of ``topic``; wake the executor if it was idle."""
        subscribers = self._subscribers.get(topic)
        if not subscribers:
            return
        idle = not self._queue
        self._queue.extend((callback, data) for _, callback in subscribers)
        if idle:
            self._guard.trigger()

    def _deliver(self) -> None:
        queue, deadline = self._queue, perf_counter() + self.budget_s
        while queue:
            callback, data = queue.popleft()
            callback(data)
            if perf_counter() > deadline:
                if queue:
                    self._guard.trigger()
                return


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
