"""One loop per namespace: the publishers of a node's loop inputs, checked on the ROS graph.

Every loop input (u, w, y, v, u_applied, stale_tick, saturation) has exactly one publisher,
the loop peer. A second one — another loop started in the same namespace, a
``ros2 topic pub``, a bag replayed into a running loop — would mix its samples into ours, and
Float64 carries nothing that tells them apart. :class:`GraphGuard` counts the publishers of each
watched topic with ``Node.get_publishers_info_by_topic`` a few times a second, and on every
sample the publishers its subscription is matched with
(``Subscription.get_publisher_count``, a local count: a new publisher is matched before its
first sample is delivered, so that sample is already caught); while a topic has more than
one, it is *intruded*: the node says so on ``/diagnostics`` (ERROR, and a counter) and in
the log, and :attr:`GraphGuard.clear` is False (the plant then applies ``safe_command``).

A peer killed with SIGKILL stays on the graph until its DDS lease expires (20 s with Fast
DDS), so a restarted peer overlaps its own ghost. When a watched stream stops for
:data:`SILENCE`, the publishers on the graph at that moment are presumed dead and are not
counted while they stay there; if the stream resumes with no newcomer on the graph, one of
them was only stopped (SIGSTOP) and they count again. A newcomer that joins while the stream
is silent and then speaks passes for a restarted peer; a topic not heard yet (``stale_tick``,
``saturation`` of a loop that never held nor saturated) has no ghosts, so a restarted plant's
ghost is reported on them until its lease expires.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from rclpy.node import Node

from hysteresis_control.nodes.health import Health

__all__ = ["GraphGuard", "Watched", "SILENCE"]

#: A watched topic without a sample for this long: its publishers are presumed dead (s).
SILENCE = 0.5

Endpoint = tuple[int, ...]


@dataclass
class Watched:
    """What the guard knows about one input topic; ``last_heard`` is set on every sample."""

    last_heard: float | None = None  # monotonic s; None: nothing yet
    matched: Callable[[], int] | None = None  # the subscription's publisher count (DDS)
    allowed: int = 1  # publishers tolerated: one plus the ghosts
    silent: bool = False
    ghosts: set[Endpoint] = field(default_factory=set)  # publishers presumed dead
    extra: int = 0  # live publishers beyond the one allowed


class GraphGuard:
    """The publisher counts of a node's loop inputs, checked every ``period``.

    Parameters
    ----------
    node : Node
        The node whose inputs these are.
    health : Health
        Where an intrusion is counted and the node's level is set.
    allowed : bool
        ``allow_multiple_publishers``: check nothing, :attr:`clear` stays True.
    consequence : str
        What the node does while an input has a second publisher, for the report.
    period : float
        Seconds between two checks of the graph.
    clock : callable
        Monotonic time in seconds, the clock of :attr:`Watched.last_heard`.
    """

    def __init__(
        self,
        node: Node,
        health: Health,
        allowed: bool,
        consequence: str,
        period: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.node, self.health, self.allowed, self.clock = node, health, allowed, clock
        self.consequence = consequence
        self.watched: dict[str, Watched] = {}
        #: No watched topic has a second live publisher (or a second one is allowed).
        self.clear = True
        if not allowed:
            node.create_timer(period, self.check)

    def watch(self, topic: str) -> Watched:
        """Check ``topic`` (fully qualified) from now on; the caller sets ``last_heard`` and
        ``matched`` and calls :meth:`heard` on every sample."""
        return self.watched.setdefault(topic, Watched())

    def heard(self, watched: Watched) -> None:
        """A sample arrived on ``watched``'s topic: note it; check now if a publisher was added."""
        watched.last_heard = self.clock()
        if (
            watched.matched is not None
            and watched.matched() > watched.allowed
            and self.clear
            and not self.allowed
        ):
            self.check()

    def check(self) -> None:
        """Count each watched topic's live publishers; report when the intruded set changes."""
        now = self.clock()
        for topic, w in self.watched.items():
            publishers = self.node.get_publishers_info_by_topic(topic)
            endpoints = {tuple(i.endpoint_gid) for i in publishers}
            w.ghosts &= endpoints
            silent = w.last_heard is not None and now - w.last_heard > SILENCE
            if silent and not w.silent:
                w.ghosts = set(endpoints)  # the stream stopped: whoever was there is presumed dead
            elif w.silent and not silent and not endpoints - w.ghosts:
                w.ghosts = set()  # it resumed with no newcomer: they were alive after all
            w.silent = silent
            w.allowed = 1 + len(w.ghosts)
            live = max(len(endpoints - w.ghosts), (w.matched() if w.matched else 0) - len(w.ghosts))
            extra = max(0, live - 1)
            if extra and not w.extra:
                names = ", ".join(
                    sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in publishers)
                )
                self.health.count(
                    "second_publisher",
                    f"{len(endpoints)} publishers on {topic} ({names}): {self.consequence}",
                )
            w.extra = extra
        self._report(sorted(t for t, w in self.watched.items() if w.extra))

    def _report(self, intruded: list[str]) -> None:
        if intruded and self.clear:
            self.health.set_state(
                Health.ERROR,
                f"more than one publisher on {', '.join(intruded)} (one loop "
                f"per namespace; allow_multiple_publishers): {self.consequence}",
            )
        elif not intruded and not self.clear:
            self.health.set_state(Health.OK, "one publisher per loop input again")
        self.clear = not intruded
