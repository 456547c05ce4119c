"""Loop timing figures — steps/s, real-time period jitter, state→command round trip, stale
ticks and stalls — and :class:`CatchUp`, which of an input's samples to answer after a stall.

Memory is bounded, whatever the run's length: totals and maxima are counted over the
whole run, percentiles over the most recent :data:`WINDOW` samples (a ring buffer).
"""

from __future__ import annotations

import numpy as np

__all__ = ["LoopTiming", "CatchUp", "WINDOW", "health_figures"]

#: Samples kept for percentiles (about a minute at 1 kHz).
WINDOW = 1 << 16

#: Steps left out of the steady-state rate: imports, JIT-cache loads and discovery.
_WARM_UP = 1000


class _Ring:
    """The last :data:`WINDOW` values of a series, plus its count and maximum."""

    def __init__(self) -> None:
        self.buf = np.empty(WINDOW)
        self.n = 0
        self.max = -np.inf

    def push(self, x: float) -> None:
        self.buf[self.n % WINDOW] = x
        self.n += 1
        if x > self.max:
            self.max = x

    def values(self) -> np.ndarray:
        return self.buf[:min(self.n, WINDOW)]


class LoopTiming:
    """Counts and latencies of the plant's loop.

    ``state_sent`` and ``command_received`` bracket the round trip y(k) → u(k);
    ``tick`` records a real-time period's start and whether a fresh command had
    arrived since the previous tick. A tick later than ``stall_gap`` after the previous one
    ends a stall of the plant itself (its process was not scheduled): the periods in between
    were never ticked (rcl's timers skip them rather than fire them back to back), so the
    plant's time stood still with it.

    Attributes
    ----------
    stale : int
        Ticks that held the last command (no fresh one since the previous tick).
    stale_run : int
        Consecutive stale ticks up to the latest one.
    stalls, missed : int
        Stalls of the plant, and the periods they skipped.
    commands : int
        Commands received.
    largest_burst : int
        The most commands received between two ticks (a catch-up burst of an upstream node).
    longest_stall : float
        The longest gap between two ticks, s.
    """

    def __init__(self, ts: float, stall_gap: float = 0.02) -> None:
        self.ts, self.stall_gap = ts, stall_gap
        self._rtt = _Ring()
        self._period_error = _Ring()
        self.stale = 0
        self.stale_run = 0
        self.stalls = 0
        self.missed = 0
        self.longest_stall = 0.0
        self.commands = 0
        self.largest_burst = 0
        self._commands = 0   # received since the latest tick
        self._sent: float | None = None
        self._t0: float | None = None
        self._last_tick: float | None = None
        self._warm: float | None = None   # time of the round trip that ends the warm-up
        self._last_rtt_end = 0.0

    @property
    def started_at(self) -> float:
        return self._t0 or 0.0

    def start(self, now: float) -> None:
        self._t0 = now

    def state_sent(self, now: float) -> None:
        self._sent = now

    def command_received(self, now: float) -> None:
        self._commands += 1
        self.commands += 1
        if self._sent is not None:
            self._rtt.push(now - self._sent)
            self._sent = None
            self._last_rtt_end = now
            if self._rtt.n == _WARM_UP:
                self._warm = now

    def tick(self, now: float, fresh: bool) -> None:
        if self._last_tick is not None:
            gap = now - self._last_tick
            self._period_error.push(abs(gap - self.ts))
            if gap >= self.stall_gap:
                self.stalls += 1
                self.missed += round(gap / self.ts) - 1
                self.longest_stall = max(self.longest_stall, gap)
            if not fresh:
                self.stale += 1
        self.stale_run = 0 if fresh else self.stale_run + 1
        self.largest_burst = max(self.largest_burst, self._commands)
        self._commands = 0
        self._last_tick = now

    def summary(self, now: float) -> dict:
        """Figures in microseconds (latencies; percentiles over the recent window) and counts."""
        out: dict = {"wall_time_s": 0.0 if self._t0 is None else now - self._t0}
        steady = self._last_rtt_end - self._warm if self._warm is not None else 0.0
        if self._rtt.n > 2 * _WARM_UP and steady > 0:
            out["steady_x_real_time"] = (self._rtt.n - _WARM_UP) * self.ts / steady
        if self._rtt.n:
            rtt = self._rtt.values() * 1e6
            out.update(round_trip_p50_us=float(np.percentile(rtt, 50)),
                       round_trip_p99_us=float(np.percentile(rtt, 99)),
                       round_trip_max_us=self._rtt.max * 1e6, round_trips=self._rtt.n)
        if self._period_error.n:
            err = self._period_error.values() * 1e6
            out.update(jitter_p50_us=float(np.percentile(err, 50)),
                       jitter_p99_us=float(np.percentile(err, 99)),
                       jitter_max_us=self._period_error.max * 1e6,
                       ticks=self._period_error.n + 1, stale_commands=self.stale,
                       stale_fraction=self.stale / self._period_error.n, stalls=self.stalls,
                       stall_missed_steps=self.missed, longest_stall_ms=self.longest_stall * 1e3,
                       commands_received=self.commands, largest_burst=self.largest_burst)
        return out


def health_figures(summary: dict) -> dict[str, int]:
    """The loop's own health for ``/diagnostics``, as whole numbers, from
    :meth:`LoopTiming.summary`."""
    keys = (
        "ticks",
        "commands_received",
        "stale_commands",
        "stalls",
        "stall_missed_steps",
        "longest_stall_ms",
        "largest_burst",
        "jitter_p99_us",
        "round_trip_p99_us",
    )
    return {k: round(summary[k]) for k in keys if k in summary}


class CatchUp:
    """Which samples of a real-time input to answer after a stall, and which to pass over.

    A node that was not scheduled for a while (its process stopped, the VM descheduled)
    finds the samples of that time queued (reliable, deep history) and takes them back to
    back. Answering each would send a burst of commands computed from old states, one per
    queued sample, into a plant that applies only the latest anyway. The producer never
    sends faster than one sample per period, so a sample is taken as part of such a backlog
    when it follows a gap of at least ``stall_gap`` (then the node cannot tell the backlog's
    oldest sample from a fresh one of a producer that stalled itself), or when it arrives
    within half a period of the previous one while the backlog the gap can have left
    (gap / ts samples) is not used up, or while it is one of more than stall_gap / ts samples
    in a row each so close to the previous: a node persistently slower than the loop builds
    a backlog without any long gap. The first sample to arrive at the loop's pace is
    answered again and ends the backlog: after a stall of the producer nothing was queued,
    and passing over the jitter of the next gap / ts samples cost a 10-minute soak its start
    (a 1.6-s stall, then 457 y passed over, the loop's safe state in its first second).

    Attributes
    ----------
    stalls : int
        Gaps of at least ``stall_gap`` seen.
    passed : int
        Samples passed over.
    last_gap : float
        The latest gap between two samples, s.
    """

    def __init__(self, ts: float, stall_gap: float) -> None:
        self.ts, self.stall_gap = ts, stall_gap
        self.stalls = 0
        self.passed = 0
        self.last_gap = 0.0
        self._last: float | None = None
        self._backlog = 0  # samples the latest stall may still have queued
        self._close = 0  # samples in a row within half a period of the previous one

    def answer(self, now: float) -> bool:
        """A sample arrived at ``now`` (s, monotonic): True to answer it, False to pass it over."""
        gap = self.last_gap = self.ts if self._last is None else now - self._last
        self._last = now
        close = gap < 0.5 * self.ts
        self._close = self._close + 1 if close else 0
        behind = close and self._close * self.ts > self.stall_gap
        if gap >= self.stall_gap:
            self.stalls += 1
            self._backlog = int(gap / self.ts)
            behind = True
        elif self._backlog:
            self._backlog = self._backlog - 1 if close else 0
            behind = behind or close
        self.passed += behind
        return not behind
