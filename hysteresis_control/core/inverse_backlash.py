r"""The exact inverse of backlash: jump across the dead band on a reversal (Tao & Kokotović 1996).

The package's backlash (:class:`~hysteresis_control.core.hysteresis.Backlash`, the play of
thesis fig. 1.3) with slope m and half-width h = width/2 is

.. math::

    v(k) = \max\bigl(m(u(k) - h),\ \min(m(u(k) + h),\ v(k-1))\bigr).

For a target w(k) the command is unique unless w(k) = v(k−1)
(G. Tao, P. V. Kokotović, *Adaptive Control of Systems with Actuator and Sensor
Nonlinearities*, Wiley 1996, ch. 3, the backlash inverse):

.. math::

    u(k) = \begin{cases}
        w(k)/m + h & w(k) > v(k-1) \quad\text{(upper contact: } v = m(u - h) = w)\\
        w(k)/m - h & w(k) < v(k-1) \quad\text{(lower contact: } v = m(u + h) = w)\\
        u(k-1)     & w(k) = v(k-1) \quad\text{(stay in the gap: } v = v(k-1))
    \end{cases}

so at a reversal of w the command jumps by 2h across the dead band. A target within rounding
(a few ulp of |w| + m·h) of v(k−1) counts as reached: otherwise the last bit of v would throw
u across the gap and back on a constant w.

State: v(k−1) is the measured output and u(k−1) the applied command, so a command the
actuator clamped is followed too.
"""

from __future__ import annotations

import math

from .held_command import HeldCommandCompensator, finite_state
from .hysteresis import Backlash

__all__ = ["BacklashInverse"]

_ROUNDING = 8.0 * 2.0 ** -52
"""Relative tolerance of "w(k) = v(k−1)": a few ulp of m(u ± h)."""


class BacklashInverse(HeldCommandCompensator):
    """u = B^{-1}[w]: the exact inverse of a :class:`Backlash` actuator (module doc).

    Parameters
    ----------
    width, slope, initial_contact, u0 :
        The actuator's dead-band width (>= 0), slope m (> 0), contact at u0 and u0, as for
        :class:`Backlash`; they set the initial v(0).

    Attributes
    ----------
    v_prev : float
        v(k−1), the last measured output.
    u : float
        u(k−1) between a step and the next (the command held in the gap).
    """

    name = "backlash_inverse"

    def __init__(self, width: float = 0.2, slope: float = 1.0, initial_contact: str = "centre",
                 u0: float = 0.0) -> None:
        super().__init__(u0)
        self._initial = Backlash(width, slope, initial_contact, u0)  # validates, gives v(0)
        self.half_width, self.slope = 0.5 * self._initial.width, self._initial.slope
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.v_prev = self.w = self._initial.v_prev

    def _command(self, w: float) -> float:
        d = w - self.v_prev
        if abs(d) <= _ROUNDING * (abs(w) + self.slope * self.half_width):
            return self.u
        return w / self.slope + math.copysign(self.half_width, d)

    def _observe(self, v: float | None, u: float, adapt: bool) -> None:
        self.u = u
        self.v_prev = self.w if v is None else v  # unmeasured: assume the target was reached

    def state_dict(self) -> dict:
        return {"kind": self.name, "u": self.u, "v_prev": self.v_prev}

    def load_state_dict(self, state: dict) -> None:
        self.u, self.v_prev = finite_state(state, ("u", "v_prev"))
