r"""The bookkeeping the baseline compensators share: hold the last command, keep the residual.

A baseline computes u(k) from w(k) and a state that follows the actuator (an exact inverse,
fig. 2.3, where v(t) = w(t) + e(t) with e the residue of the inverse; or a gain, u = w / k̂).
Subclasses say only how:

* ``_command(w) -> u``: the command for a finite target w(k);
* ``_observe(v, u, adapt)``: the measured output v(k) (None when it was not finite) and the
  command u that produced it (the one :meth:`learn` was given, else the last returned).

The rest of the :class:`~hysteresis_control.core.compensator.Compensator` contract is here:
a non-finite w holds the last u, the residual w(k) − v(k) is kept from finite v only, and
nothing ever returns NaN.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Iterable, Mapping

from .compensator import Compensator

__all__ = ["HeldCommandCompensator", "finite_state"]


def finite_state(state: Mapping, keys: Iterable[str]) -> list[float]:
    """``state[key]`` as floats for every key; ValueError if one is missing or not finite."""
    try:
        values = [float(state[k]) for k in keys]
    except (KeyError, TypeError) as exc:
        raise ValueError(f"state lacks or mistypes {exc}") from None
    if not all(math.isfinite(x) for x in values):
        raise ValueError(f"non-finite value in state {dict(zip(keys, values))}")
    return values


class HeldCommandCompensator(Compensator):
    """A compensator whose u(k) is a function of w(k) and a tracked state (see module doc).

    Attributes
    ----------
    u : float
        The last command returned (held while w is not finite).
    w : float
        The last finite target.
    residual : float
        w(k) − v(k) of the last finite v.
    """

    def __init__(self, u0: float = 0.0) -> None:
        self.u0 = float(u0)

    def reset(self) -> None:
        self.u = self.u0
        self.w = 0.0
        self.residual = 0.0

    def step(self, w: float) -> float:
        w = float(w)
        if math.isfinite(w):
            u = self._command(w)
            if math.isfinite(u):
                self.w, self.u = w, u
        return self.u

    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        """Take the measured v(k); ``u``: the command that produced it (None: the last
        returned one); ``adapt=False`` records v and u but leaves any estimate alone."""
        v = float(v)
        measured = v if math.isfinite(v) else None
        if measured is not None:
            self.residual = self.w - measured
        applied = float(u) if u is not None and math.isfinite(u) else self.u
        self._observe(measured, applied, adapt)

    def diagnostics(self) -> dict:
        return {"residual": self.residual, "u": self.u, "diverged": False}

    @abc.abstractmethod
    def _command(self, w: float) -> float:
        """u(k) for the finite target w(k)."""

    @abc.abstractmethod
    def _observe(self, v: float | None, u: float, adapt: bool) -> None:
        """Follow the actuator: its output v(k) (None: not measured) for the command u."""
