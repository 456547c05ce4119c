"""Accuracy figures of chapter 7: small pure functions on sampled arrays.

The thesis states its goal as "asymptotic position tracking accuracy within 0.005
units": max |x − x_d| once the transient is over. "Over" is the first reference period
for cyclic references, or a given settling time.
"""

from __future__ import annotations

import numpy as np

__all__ = ["window", "max_abs", "rms", "percent_of_range", "tracking_summary"]


def window(
    t: np.ndarray, x: np.ndarray, start: float = -np.inf, stop: float = np.inf
) -> np.ndarray:
    """The samples of x with start <= t < stop (t and x of equal length)."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    if t.shape != x.shape:
        raise ValueError(f"t and x need the same shape, got {t.shape} and {x.shape}")
    return x[(t >= start) & (t < stop)]


def max_abs(x: np.ndarray) -> float:
    """max |x|; NaN for an empty array (no samples in the window)."""
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x))) if x.size else float("nan")


def rms(x: np.ndarray) -> float:
    """√(mean x²); NaN for an empty array."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def percent_of_range(value: float, signal: np.ndarray) -> float:
    """100·value / (max − min of signal): an error as a share of the travel."""
    signal = np.asarray(signal, dtype=float)
    span = float(np.max(signal) - np.min(signal)) if signal.size else 0.0
    return 100.0 * value / span if span > 0.0 else float("nan")


def tracking_summary(trajectory, settle_time: float, residual_window: float) -> dict[str, float]:
    """Tracking and compensation figures of one run.

    Parameters
    ----------
    trajectory : Mapping
        Arrays ``t``, ``reference``, ``tracking_error`` (x − x_d), ``compensation_error``
        (w − v), as :class:`~hysteresis_control.core.simulator.Trajectory` holds them.
    settle_time : float
        Samples with t >= settle_time count as converged (e.g. one reference period).
    residual_window : float
        The compensation residual is taken over the last ``residual_window`` seconds.

    Returns
    -------
    dict
        ``tracking_max``, ``tracking_rms`` (after settling), ``tracking_max_percent``
        (of the reference's range), ``compensation_max`` (w − v over the last window).
    """
    t = np.asarray(trajectory["t"], dtype=float)
    settled = window(t, trajectory["tracking_error"], settle_time)
    tail = window(t, trajectory["compensation_error"], t[-1] - residual_window if t.size else 0.0)
    e_max = max_abs(settled)
    return {
        "tracking_max": e_max,
        "tracking_rms": rms(settled),
        "tracking_max_percent": percent_of_range(e_max, trajectory["reference"]),
        "compensation_max": max_abs(tail),
    }
