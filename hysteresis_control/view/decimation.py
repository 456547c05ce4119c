"""Decimation of a topic to the viewer rate, on a time grid shared by every topic.

A sample is kept when it is the first of its topic in a period of the grid (multiples of
1/rate since the epoch, by the time it was received). Every topic's k-th kept sample then
falls in the same period, so a plot that pairs two topics sample by sample (Foxglove's XY
plot) pairs samples of the same instant; and since the stamps, not the wake-ups of the
viewer, decide, a viewer that wakes late still keeps one sample a period.
"""

from __future__ import annotations

__all__ = ["Decimator"]


class Decimator:
    """Which samples of several topics to keep.

    Parameters
    ----------
    rate_hz : float
        Samples kept per topic and second, at most.
    topics : int
        Number of topics (indexed 0 … topics − 1).
    """

    def __init__(self, rate_hz: float, topics: int) -> None:
        self.period_ns = round(1e9 / rate_hz)
        self._next_ns = [0] * topics

    def keep(self, topic: int, stamp_ns: int) -> bool:
        """Whether to keep a sample of ``topic`` received at ``stamp_ns``.

        Parameters
        ----------
        topic : int
            Topic index.
        stamp_ns : int
            When it was received (ns); samples of one topic come in order.

        Returns
        -------
        bool
            True for the topic's first sample in this period.
        """
        if stamp_ns < self._next_ns[topic]:
            return False
        self._next_ns[topic] = (stamp_ns // self.period_ns + 1) * self.period_ns
        return True
