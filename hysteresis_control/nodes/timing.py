"""Loop timing figures: steps/s, real-time period jitter, state→command round trip."""

from __future__ import annotations

import numpy as np

__all__ = ["LoopTiming"]


class LoopTiming:
    """Counts and latencies of one node's loop, kept in preallocated blocks.

    ``state_sent`` and ``command_received`` bracket the round trip y(k) → u(k);
    ``tick`` records a real-time period's start and whether a fresh command had
    arrived since the previous tick.
    """

    _BLOCK = 1 << 16

    def __init__(self, ts: float) -> None:
        self.ts = ts
        self._rtt = np.empty(self._BLOCK)
        self._rtt_end = np.empty(self._BLOCK)
        self._n_rtt = 0
        self._ticks = np.empty(self._BLOCK)
        self._n_ticks = 0
        self.stale = 0
        self._sent = None
        self._t0 = None

    @property
    def started_at(self) -> float:
        return self._t0 or 0.0

    def start(self, now: float) -> None:
        self._t0 = now

    def state_sent(self, now: float) -> None:
        self._sent = now

    def command_received(self, now: float) -> None:
        if self._sent is not None:
            self._rtt_end, _ = self._push(self._rtt_end, self._n_rtt, now)
            self._rtt, self._n_rtt = self._push(self._rtt, self._n_rtt, now - self._sent)
            self._sent = None

    def tick(self, now: float, fresh: bool) -> None:
        self._ticks, self._n_ticks = self._push(self._ticks, self._n_ticks, now)
        if not fresh and self._n_ticks > 1:
            self.stale += 1

    @staticmethod
    def _push(buf: np.ndarray, n: int, x: float) -> tuple[np.ndarray, int]:
        if n == buf.size:
            buf = np.concatenate([buf, np.empty(buf.size)])
        buf[n] = x
        return buf, n + 1

    def summary(self, now: float) -> dict:
        """Figures in microseconds (latencies) and per-step counts."""
        out: dict = {"wall_time_s": 0.0 if self._t0 is None else now - self._t0}
        if self._n_rtt > 2000:
            # Steady state: the first second of steps pays for imports, JIT-cache loads, discovery.
            steady = self._rtt_end[self._n_rtt - 1] - self._rtt_end[999]
            out["steady_x_real_time"] = (self._n_rtt - 1000) * self.ts / steady if steady > 0 else 0.0
        rtt = self._rtt[:self._n_rtt] * 1e6
        if rtt.size:
            out.update(round_trip_p50_us=float(np.percentile(rtt, 50)),
                       round_trip_p99_us=float(np.percentile(rtt, 99)),
                       round_trip_max_us=float(rtt.max()), round_trips=int(rtt.size))
        if self._n_ticks > 1:
            period_err = (np.diff(self._ticks[:self._n_ticks]) - self.ts) * 1e6
            out.update(jitter_p50_us=float(np.percentile(np.abs(period_err), 50)),
                       jitter_p99_us=float(np.percentile(np.abs(period_err), 99)),
                       jitter_max_us=float(np.abs(period_err).max()),
                       ticks=self._n_ticks, stale_commands=self.stale,
                       stale_fraction=self.stale / (self._n_ticks - 1))
        return out
