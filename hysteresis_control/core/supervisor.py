"""Safe mode for a learning compensator that runs away.

When the wrapped compensator reports ``diverged`` (its residual or weights ran away,
see :class:`~hysteresis_control.core.drnn_compensator.DRNNCompensator`), the loop falls
back to pass-through (u = w, clipped to the learner's ``command_limit``: the controller's
sliding term alone fights the hysteresis, as in Fig. 2.2), the learner is reset to its
initial weights, and after ``holdoff_steps`` it takes over again and relearns. The simulator
and the node use this same object, so a lock-step run and a simulation fall back at the same
step.

The loop's safe state (:mod:`hysteresis_control.core.safety`: the tracking error left its
bound) is the same pass-through, latched: :meth:`SupervisedCompensator.enter_safe_state`,
and the learner neither adapts nor takes over again until :meth:`reset`.
"""

from __future__ import annotations

import math

from hysteresis_control.core.inverse import PassThrough

__all__ = ["SupervisedCompensator"]


class SupervisedCompensator:
    """Compensator interface around ``inner``, with pass-through fallback.

    Parameters
    ----------
    inner : Compensator
        The learning compensator; its attribute ``diverged`` says it ran away.
    holdoff_steps : int
        Steps in pass-through before the reset learner takes over again (>= 1).
    fallback_gain : float
        Safe mode applies u = g·w. g = 1 is the loop without compensator; g ≈ 1/c, the
        inverse of the hysteresis' mean slope, keeps the loop gain the controller was tuned
        for (without it the third-order examples diverge in safe mode).
    """

    def __init__(self, inner, holdoff_steps: int = 1000, fallback_gain: float = 1.0) -> None:
        if holdoff_steps < 1:
            raise ValueError(f"holdoff_steps must be >= 1, got {holdoff_steps}")
        if not fallback_gain > 0.0:
            raise ValueError(f"fallback_gain must be > 0, got {fallback_gain}")
        self.inner, self.holdoff_steps = inner, int(holdoff_steps)
        self._inner_step, self._inner_learn = inner.step, inner.learn  # bound once: the hot path
        self.fallback_gain = float(fallback_gain)
        self.fallback = PassThrough()
        self.reset()

    def reset(self) -> None:
        self.inner.reset()
        self.fallback.reset()
        self.remaining = 0
        self.fallbacks = 0
        self.last_reason = ""
        self.safe_state = False

    @property
    def in_fallback(self) -> bool:
        return self.remaining > 0

    def enter_safe_state(self) -> None:
        """Pass-through from the next step on, until :meth:`reset`: the loop's safe state."""
        self.safe_state = True
        self.remaining = max(self.remaining, 1)

    def step(self, w: float) -> float:
        if not self.remaining:
            return self._inner_step(w)
        # The compensator's command limit holds in safe mode too.
        limit = getattr(self.inner, "command_limit", math.inf)
        return min(limit, max(-limit, self.fallback_gain * self.fallback.step(w)))

    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        """The learner's learn (``adapt=False``: it records v and u, changes nothing), or in
        pass-through the fallback's, counting the hold-off down (not in the safe state)."""
        if self.remaining:
            self.fallback.learn(v, u)
            self.remaining -= not self.safe_state
            return
        if not adapt:
            self._inner_learn(v, u, adapt=False)
            return
        self._inner_learn(v, u)
        if self.inner.diverged:
            self.fallbacks += 1
            self.last_reason = getattr(self.inner, "diverge_reason", "")
            self.inner.reset()
            self.remaining = self.holdoff_steps

    def diagnostics(self) -> dict:
        d = dict(self.fallback.diagnostics() if self.remaining else self.inner.diagnostics())
        d.update(fallback=self.in_fallback, fallbacks=self.fallbacks, safe_state=self.safe_state)
        return d

    def state_dict(self) -> dict:
        return self.inner.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.inner.load_state_dict(state)
