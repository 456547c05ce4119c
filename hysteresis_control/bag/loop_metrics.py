"""How well a recorded run tracked: errors after convergence and missed steps.

Float64 samples carry no step number, so samples are paired per step by count: the
k-th sample of every loop topic belongs to step k (the topic contract's rule). A step
missed by one topic therefore shifts its later samples; the missed-step count says when
that happened.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..topics import CLOCK_TOPIC, LOOP_TOPICS
from .reader import BagContents


def signal(bag: BagContents, name: str) -> np.ndarray | None:
    """Values of loop topic ``name`` (found under any namespace), or None."""
    for topic in bag.topics.values():
        if topic.base_name == name and topic.values is not None and topic.count:
            return topic.values
    return None


def dominant_period(values: np.ndarray, ts: float) -> float | None:
    """Period of the strongest non-DC spectral line of a signal.

    Parameters
    ----------
    values : numpy.ndarray
        Uniformly sampled signal.
    ts : float
        Sample time in seconds.

    Returns
    -------
    float or None
        Period in seconds, or None for a constant signal or fewer than 4 samples.
    """
    centred = values - values.mean()
    if len(values) < 4 or not np.any(centred):
        return None
    spectrum = np.abs(np.fft.rfft(centred))
    peak = int(np.argmax(spectrum[1:])) + 1
    return len(values) * ts / peak


def _error_stats(error: np.ndarray, start: int) -> dict[str, Any] | None:
    """RMS and max |error| from sample ``start`` on."""
    tail = error[start:]
    if not len(tail):
        return None
    return {"rms": float(np.sqrt(np.mean(tail**2))), "max_abs": float(np.max(np.abs(tail))),
            "samples": len(tail)}


def _difference(bag: BagContents, recorded: str, a: str, b: str) -> np.ndarray | None:
    """A recorded error topic, else ``a - b`` paired by sample index."""
    error = signal(bag, recorded)
    if error is not None:
        return error
    left, right = signal(bag, a), signal(bag, b)
    if left is None or right is None:
        return None
    n = min(len(left), len(right))
    return left[:n] - right[:n]


def expected_steps(bag: BagContents, ts: float) -> int:
    """Steps the run went through: ``/clock`` messages in lock-step, else span / ts + 1.

    Parameters
    ----------
    bag : BagContents
        The bag.
    ts : float
        Sample time in seconds.

    Returns
    -------
    int
        Number of steps.
    """
    clock = bag.topics.get(CLOCK_TOPIC)
    if clock is not None and clock.count:
        return int(np.unique(clock.values).size)
    loop = [t.log_time_ns for t in bag.topics.values() if t.base_name in LOOP_TOPICS and t.count]
    if not loop:
        return 0
    span = max(int(t.max()) for t in loop) - min(int(t.min()) for t in loop)
    return round(span * 1e-9 / ts) + 1


def reference_period(run_info: dict[str, Any]) -> float | None:
    """The reference's period from the controller parameters the bag carries, if cyclic."""
    from hysteresis_control.build import build_reference
    from hysteresis_control.params import ParameterError, validate

    params = (run_info.get("parameters") or {}).get("gnnc_controller")
    if not params:
        return None
    try:
        return build_reference(validate("gnnc_controller", params)).period
    except (ParameterError, ValueError, KeyError):
        return None


def _events(bag: BagContents, name: str) -> np.ndarray | None:
    """Samples of an event topic (``saturation``, ``safe_state``): empty if the topic was
    recorded without a sample, None if it was not recorded."""
    values = signal(bag, name)
    if values is not None:
        return values
    recorded = any(t.base_name == name for t in bag.topics.values())
    return np.zeros(0) if recorded else None


def loop_metrics(bag: BagContents, ts: float, settle: float | None = None) -> dict[str, Any]:
    """Tracking and compensation quality after convergence, and missed steps.

    Parameters
    ----------
    bag : BagContents
        The bag.
    ts : float
        Sample time in seconds.
    settle : float, optional
        Seconds to skip before measuring; default one period of the reference (its
        strongest spectral line), or 0 for an acyclic or absent reference.

    Returns
    -------
    dict
        ``settle_s``, ``tracking_error`` and ``compensation_error`` (``rms``,
        ``max_abs``, ``samples``; None when the signals are missing), ``steps``,
        ``missed_steps`` (per loop topic: steps without a sample), ``saturated_share``
        (steps with the actuator at a limit, per step: the nonzero samples of ``saturation``,
        which the plant publishes on each such step and a simulation on every step) and
        ``safe_state`` (whether the loop entered its safe state); the last two None when
        their topics were not recorded.
    """
    if settle is None:
        settle = reference_period(bag.run_info)
    if settle is None:
        reference = signal(bag, "reference")
        settle = (dominant_period(reference, ts) if reference is not None else None) or 0.0
    start = round(settle / ts)
    tracking = _difference(bag, "tracking_error", "y", "reference")
    compensation = _difference(bag, "compensation_error", "w", "v")
    steps = expected_steps(bag, ts)
    missed = {
        topic.name: max(0, steps - topic.count)
        for topic in bag.topics.values()
        if topic.base_name in LOOP_TOPICS
    }
    saturation, safe_state = _events(bag, "saturation"), _events(bag, "safe_state")
    return {
        "settle_s": float(settle),
        "tracking_error": None if tracking is None else _error_stats(tracking, start),
        "compensation_error": None if compensation is None else _error_stats(compensation, start),
        "steps": steps,
        "missed_steps": missed,
        "saturated_share": None if saturation is None or not steps
        else float(np.count_nonzero(saturation)) / steps,
        "safe_state": None if safe_state is None else bool(np.any(safe_state)),
    }
