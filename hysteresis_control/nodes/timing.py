"""Loop timing figures: steps/s, real-time period jitter, state→command round trip.

Memory is bounded, whatever the run's length: totals and maxima are counted over the
whole run, percentiles over the most recent :data:`WINDOW` samples (a ring buffer).
"""

from __future__ import annotations

import numpy as np

__all__ = ["LoopTiming", "WINDOW"]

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
    arrived since the previous tick.
    """

    def __init__(self, ts: float) -> None:
        self.ts = ts
        self._rtt = _Ring()
        self._period_error = _Ring()
        self.stale = 0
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
        if self._sent is not None:
            self._rtt.push(now - self._sent)
            self._sent = None
            self._last_rtt_end = now
            if self._rtt.n == _WARM_UP:
                self._warm = now

    def tick(self, now: float, fresh: bool) -> None:
        if self._last_tick is not None:
            self._period_error.push(abs(now - self._last_tick - self.ts))
            if not fresh:
                self.stale += 1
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
                       stale_fraction=self.stale / self._period_error.n)
        return out
