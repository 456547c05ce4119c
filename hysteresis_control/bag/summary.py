"""Per-topic facts of a bag: type, count, rate, time span and gaps."""

from __future__ import annotations

from typing import Any

import numpy as np

from .reader import BagContents, TopicData

GAP_FACTOR = 1.5
"""An interval longer than this many median intervals counts as a gap."""


def topic_summary(topic: TopicData) -> dict[str, Any]:
    """Facts about one topic.

    Parameters
    ----------
    topic : TopicData
        The topic as read.

    Returns
    -------
    dict
        ``type``, ``count``, ``first_s``/``last_s`` (log time), ``rate_hz`` (mean),
        ``median_period_s``, ``gaps`` (intervals > 1.5 median) and ``max_gap_s``.
    """
    times = topic.log_time_ns.astype(np.float64) * 1e-9
    summary: dict[str, Any] = {"type": topic.msgtype, "count": topic.count}
    if topic.count:
        summary.update(first_s=float(times[0]), last_s=float(times[-1]))
    if topic.count > 1:
        intervals = np.diff(np.sort(times))
        median = float(np.median(intervals))
        span = float(times.max() - times.min())
        summary.update(
            rate_hz=(topic.count - 1) / span if span > 0 else None,
            median_period_s=median,
            gaps=int(np.count_nonzero(intervals > GAP_FACTOR * median)) if median > 0 else 0,
            max_gap_s=float(intervals.max()),
        )
    return summary


def bag_summary(bag: BagContents) -> dict[str, Any]:
    """Facts about a whole bag.

    Parameters
    ----------
    bag : BagContents
        The bag as read.

    Returns
    -------
    dict
        ``path``, ``message_count``, ``start_s``, ``duration_s`` and ``topics``
        (name → :func:`topic_summary`).
    """
    stamps = [t.log_time_ns for t in bag.topics.values() if t.count]
    start = min(int(s.min()) for s in stamps) if stamps else 0
    end = max(int(s.max()) for s in stamps) if stamps else 0
    return {
        "path": str(bag.path),
        "message_count": bag.message_count,
        "start_s": start * 1e-9,
        "duration_s": (end - start) * 1e-9,
        "topics": {name: topic_summary(topic) for name, topic in bag.topics.items()},
    }
