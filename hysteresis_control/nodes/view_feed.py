"""The view feed: a loop topic's samples decimated where they are published, for a viewer.

A viewer in a process of its own that subscribed to the 1 kHz loop topics would be handed
every sample of every topic: a hand-over in the loop's critical path per sample, and the
viewer's own work on samples it then drops, on the loop's cores (docs/benchmarks.md, Live
view). So each loop node also publishes, on ``view/<topic>``
(:func:`~hysteresis_control.topics.view_feed_topic`), the samples a
:class:`~hysteresis_control.view.decimation.Decimator` at ``view_rate`` keeps by the wall clock
at publication: of each topic the first in every period of one grid, the grid all nodes share,
so a plot that pairs two topics sample by sample (Foxglove's XY plot) pairs samples of the
same instant. The feed is published only while someone listens to it; ``live_view`` does
(its ``source: feed``), so watching the loop hands the viewer ``view_rate`` samples a second
of each topic instead of 1 000.
"""

from __future__ import annotations

import time
from typing import Any

from hysteresis_control.view.decimation import Decimator

__all__ = ["FeedingPublisher"]


class FeedingPublisher:
    """A loop topic's publisher that also feeds the decimated samples to the topic's view feed.

    Other attributes are those of the wrapped publisher; the subscription count is both
    publishers' (a viewer of the feed is an observer of the topic: a node waiting for its
    observers waits for it).

    Parameters
    ----------
    publisher : rclpy.publisher.Publisher or LoopPublisher
        The loop topic's publisher.
    feed : rclpy.publisher.Publisher
        The publisher of its view feed.
    rate_hz : float
        Samples fed per second, at most (> 0).

    Attributes
    ----------
    listened : bool
        Whether the feed has a subscriber, as :meth:`refresh` last saw it (a count per sample
        would cost a call into the middleware every step).
    """

    __slots__ = ("_publisher", "_feed", "_keep", "listened", "publish")

    def __init__(self, publisher: Any, feed: Any, rate_hz: float) -> None:
        self._publisher, self._feed = publisher, feed
        self._keep = Decimator(rate_hz, 1).keep
        self.listened = False
        self.publish = publisher.publish
        """Publish one serialized sample (and feed it, while listened, if the decimation keeps
        it): the wrapped publisher's own ``publish`` while nobody listens, so an unwatched
        loop pays nothing per sample."""

    def _publish_and_feed(self, data: bytes) -> None:
        self._publisher.publish(data)
        if self._keep(0, time.time_ns()):
            self._feed.publish(data)

    def refresh(self) -> None:
        """Look up whether the feed has a subscriber now, and publish accordingly."""
        self.listened = self._feed.get_subscription_count() > 0
        self.publish = self._publish_and_feed if self.listened else self._publisher.publish

    def get_subscription_count(self) -> int:
        """Subscriptions of the topic plus those of its feed."""
        return self._publisher.get_subscription_count() + self._feed.get_subscription_count()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._publisher, name)
