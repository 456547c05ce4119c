"""What to republish from a bag and when: the replay plan and its wall-clock scheduler.

No ROS here: :func:`play` calls a ``publish(topic_index, cdr_bytes)`` function, so the
node, the CLI and the tests share one scheduler. Timing: the scheduler sleeps until
:data:`SPIN_MARGIN_S` before a message's due time, then spins on ``time.perf_counter``.
The process's timer slack is cut to 1 µs first (Linux ``PR_SET_TIMERSLACK``): with the
default 50 µs slack ``time.sleep`` overshoots by 50–100 µs. A wider spin margin is worse,
not better: spinning 1 ms before every message of a 1 kHz bag kept a core busy, and the
scheduler then preempted the player for whole time slices (p99 lateness 11.8 ms, measured
with a recorder on the same two cores).
"""

from __future__ import annotations

import ctypes
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..topics import CLOCK, CLOCK_TOPIC
from .cdr import encode_clock
from .reader import BagContents

SPIN_MARGIN_S = 150e-6
"""Sleep until this long before a due time, then busy-wait."""

_PR_SET_TIMERSLACK = 29


def _tighten_timer_slack() -> None:
    """Ask Linux for 1 µs timer slack (best effort: elsewhere sleeps stay as they are)."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(1000), 0, 0, 0)
    except (OSError, AttributeError):
        pass


@dataclass(frozen=True)
class PlaybackPlan:
    """Messages to publish, in bag-time order.

    Attributes
    ----------
    topics : tuple of str
        Output topic names (after remapping); a message's topic is an index into this.
    msgtypes : tuple of str
        ROS type of each output topic.
    times_ns : numpy.ndarray
        int64 bag time of each message, non-decreasing.
    topic_index : numpy.ndarray
        Output topic of each message.
    data : list of bytes
        CDR of each message.
    """

    topics: tuple[str, ...]
    msgtypes: tuple[str, ...]
    times_ns: np.ndarray
    topic_index: np.ndarray
    data: list[bytes]


@dataclass(frozen=True)
class PlaybackStats:
    """How a replay went.

    Attributes
    ----------
    messages : int
        Messages published.
    wall_s : float
        Wall time from first to last publish.
    lateness_s : numpy.ndarray
        Per message: publish instant minus due instant (empty when unpaced).
    """

    messages: int
    wall_s: float
    lateness_s: np.ndarray

    def as_dict(self) -> dict[str, float | int | None]:
        """Figures for a report: count, wall time, msgs/s, lateness p50/p99/max in ms."""
        lateness = self.lateness_s * 1e3

        def pct(q: float) -> float | None:
            return float(np.percentile(lateness, q)) if len(lateness) else None

        return {
            "messages": self.messages,
            "wall_s": self.wall_s,
            "messages_per_s": self.messages / self.wall_s if self.wall_s > 0 else None,
            "lateness_p50_ms": pct(50),
            "lateness_p99_ms": pct(99),
            "lateness_max_ms": float(lateness.max()) if len(lateness) else None,
        }


def parse_remap(rules: Sequence[str]) -> dict[str, str]:
    """``["from:=to", …]`` → ``{"/from": "/to"}`` (names made absolute).

    Parameters
    ----------
    rules : sequence of str
        Remapping rules.

    Returns
    -------
    dict of str to str
        Recorded name → published name.

    Raises
    ------
    ValueError
        A rule without ``:=``.
    """
    remap = {}
    for rule in rules:
        source, sep, target = rule.partition(":=")
        if not sep or not source or not target:
            raise ValueError(f"remap rule {rule!r} must look like from:=to")
        remap["/" + source.lstrip("/")] = "/" + target.lstrip("/")
    return remap


def build_plan(
    bag: BagContents,
    topics: Sequence[str] = (),
    remap: Mapping[str, str] | None = None,
    start_offset: float = 0.0,
    clock: bool = True,
) -> PlaybackPlan:
    """Choose, rename and order a bag's messages for replay.

    Parameters
    ----------
    bag : BagContents
        Read with ``keep_raw=True``.
    topics : sequence of str
        Recorded topics to replay (relative names are taken as absolute); empty: all.
    remap : Mapping, optional
        Recorded name → published name (see :func:`parse_remap`).
    start_offset : float
        Skip the first seconds of the bag.
    clock : bool
        Publish ``/clock`` with the bag time of each message group, unless ``/clock``
        itself is among the replayed topics.

    Returns
    -------
    PlaybackPlan
        The plan.

    Raises
    ------
    ValueError
        A requested topic is not in the bag.
    """
    wanted = ["/" + t.lstrip("/") for t in topics] or list(bag.topics)
    missing = sorted(set(wanted) - set(bag.topics))
    if missing:
        raise ValueError(f"topics not in {bag.path}: {missing}; it has {sorted(bag.topics)}")
    remap = remap or {}
    chosen = [bag.topics[name] for name in wanted]
    times = np.concatenate([t.log_time_ns for t in chosen])
    position = np.concatenate([t.sequence for t in chosen])
    index = np.concatenate([np.full(t.count, i, dtype=np.int64) for i, t in enumerate(chosen)])
    data = [raw for t in chosen for raw in t.raw]
    first = int(min(t.log_time_ns.min() for t in bag.topics.values() if t.count))
    keep = times >= first + round(start_offset * 1e9)
    times, position, index = times[keep], position[keep], index[keep]
    data = [raw for raw, kept in zip(data, keep.tolist()) if kept]
    names = [remap.get(t.name, t.name) for t in chosen]
    msgtypes = [t.msgtype for t in chosen]
    if clock and CLOCK_TOPIC not in wanted and len(times):
        stamps = np.unique(times)
        names.append(remap.get(CLOCK_TOPIC, CLOCK_TOPIC))
        msgtypes.append(CLOCK)
        times = np.concatenate([times, stamps])
        # Position -1 puts each generated /clock ahead of the messages of its stamp.
        position = np.concatenate([position, np.full(len(stamps), -1)])
        index = np.concatenate([index, np.full(len(stamps), len(names) - 1)])
        data += [encode_clock(stamp) for stamp in stamps.tolist()]
    # Bag time first, then the bag's order (the file's among equal stamps): /clock(k) stays
    # ahead of step k.
    order = np.lexsort((position, times))
    times, index, data = times[order], index[order], [data[i] for i in order.tolist()]
    return PlaybackPlan(tuple(names), tuple(msgtypes), times, index, data)


def play(
    plan: PlaybackPlan,
    publish: Callable[[int, bytes], None],
    rate: float | None = 1.0,
    repeat: int | None = 1,
    stop: Callable[[], bool] = lambda: False,
) -> PlaybackStats:
    """Publish a plan at ``rate`` × bag time.

    Parameters
    ----------
    plan : PlaybackPlan
        From :func:`build_plan`.
    publish : callable
        ``publish(topic_index, cdr_bytes)``.
    rate : float or None
        Speed factor (0.1 … any); None, 0 or inf: as fast as possible.
    repeat : int or None
        Passes over the plan; None: until ``stop``.
    stop : callable
        Asked before each message; True ends the replay there (a Ctrl-C).

    Returns
    -------
    PlaybackStats
        Count, wall time and lateness.
    """
    paced = bool(rate) and math.isfinite(rate)
    if paced:
        _tighten_timer_slack()
    times_s = (plan.times_ns - (plan.times_ns[0] if len(plan.times_ns) else 0)) * 1e-9
    due_offsets = (times_s / rate).tolist() if paced else []
    topics, data = plan.topic_index.tolist(), plan.data
    lateness: list[float] = []
    clock = time.perf_counter
    start = clock()
    passes = sent = 0
    while (repeat is None or passes < repeat) and not stop():
        if not paced:
            for i, raw in zip(topics, data):
                if stop():
                    break
                publish(i, raw)
                sent += 1
        else:
            origin = clock()
            for i, raw, offset in zip(topics, data, due_offsets):
                if stop():
                    break
                due = origin + offset
                remaining = due - clock()
                if remaining > SPIN_MARGIN_S:
                    time.sleep(remaining - SPIN_MARGIN_S)
                now = clock()
                while now < due:
                    now = clock()
                lateness.append(now - due)
                publish(i, raw)
                sent += 1
        passes += 1
    return PlaybackStats(sent, clock() - start, np.asarray(lateness))
