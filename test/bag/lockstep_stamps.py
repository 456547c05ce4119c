"""The log times a lock-step bag carries, recorded or simulated (see
``hysteresis_control.topics.AFTER_THE_STEP``)."""

from hysteresis_control.topics import AFTER_THE_STEP


def expected_stamps(topic: str, steps: int, ts_ns: int = 1_000_000) -> list[int]:
    """Step k at k·ts; v(k) and the residual, published after the step, at (k + 1)·ts, the
    last one included."""
    lag = topic in AFTER_THE_STEP
    return [(k + lag) * ts_ns for k in range(steps)]
