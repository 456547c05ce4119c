"""The log times a lock-step bag carries, recorded or simulated (see ``msgtypes.AFTER_THE_STEP``)."""

from hysteresis_control.bag.msgtypes import AFTER_THE_STEP


def expected_stamps(topic: str, steps: int, ts_ns: int = 1_000_000) -> list[int]:
    """Step k at k·ts; v(k) and the residual, published after the step, on the next clock
    (the last clock for the last step)."""
    lag = topic in AFTER_THE_STEP
    return [min(k + lag, steps - 1) * ts_ns for k in range(steps)]
