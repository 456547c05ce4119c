r"""The inverse compensator's interface, the open-loop driver, and the turning-point predictor.

One loop step k (thesis §6.4; docs/design.md, "One step of the loop")::

    u = comp.step(w)      # w(k) -> u(k); uses only w(k) and what learn() stored (v(k-1), ...)
    v = actuator.step(u)
    comp.learn(v)         # v(k): adapt from e(k) = w(k) - v(k), store v(k) for step k+1

In real time the actuator may not have applied u(k) (it arrived late and the last command
was held, or it was clamped): ``learn(v, u)`` then names the command that did produce v,
and the next step starts from it. Learning a held command's v as the answer to the new u
teaches the compensator a slope of zero: with ~1 burst of ten held steps a second, example
7.1 tracks 60 times worse (test_learning_from_the_applied_command_survives_held_commands),
and in a real-time run it ran away.

The compensators: the DRNN compensator of chapter 5
(:mod:`~hysteresis_control.core.drnn_compensator`), its model-free and §5.2 variants
(:mod:`~hysteresis_control.core.model_free`,
:mod:`~hysteresis_control.core.identifier_compensator`), and the baselines (exact inverses,
pass-through, gain-matched pass-through).
"""

from __future__ import annotations

import abc
import math

import numpy as np
from numba import njit

__all__ = ["Compensator", "compensate", "predicted_travel"]


class Compensator(abc.ABC):
    """Hysteresis inverse compensator: w(k) -> u(k), learning from the measured v(k).

    A non-finite w holds the last valid u; a non-finite v is not learned from. No method
    ever returns NaN.
    """

    name = "compensator"

    @abc.abstractmethod
    def step(self, w: float) -> float:
        """u(k) for the desired actuator output w(k)."""

    @abc.abstractmethod
    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        """Adapt from the actuator output v(k); ``u``: the command that produced it, if it
        may differ from the last step()'s (None: that one). ``adapt=False`` records v and u
        as the step memory but changes no weight or estimate (a saturated actuator, a stale
        real-time tick, the loop's safe state)."""

    @abc.abstractmethod
    def reset(self) -> None:
        """Initial weights and state."""

    @abc.abstractmethod
    def diagnostics(self) -> dict:
        """At least {'residual': w(k) − v(k), 'u': u(k), 'diverged': bool}."""

    @abc.abstractmethod
    def state_dict(self) -> dict:
        """JSON-able learned state."""

    @abc.abstractmethod
    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; ValueError on wrong shapes or non-finite values."""


def compensate(compensator: Compensator, actuator, w) -> tuple[np.ndarray, np.ndarray]:
    """Drive ``actuator`` through ``compensator`` along the desired outputs ``w`` (Fig. 5.3).

    u(k) = C(w(k)), v(k) = H(u(k)), then C learns from v(k): the inverse-learning loop of
    chapter 5 without a plant. Returns the arrays (u, v).
    """
    w = np.asarray(w, dtype=float)
    u, v = np.empty_like(w), np.empty_like(w)
    for k, wk in enumerate(w.tolist()):
        u[k] = compensator.step(wk)
        v[k] = actuator.step(u[k])
        compensator.learn(v[k])
    return u, v


@njit(cache=True)
def predicted_travel(w0: float, w1: float, w2: float, direction: float) -> float:
    """Remaining travel of w in ``direction`` before it turns: ẇ²/(2|ẅ|).

    ẇ and ẅ are the backward differences of w(k), w(k−1), w(k−2) (per step). 0 if w already
    moves the other way, ∞ if it is not decelerating (or its history is missing). Every
    compensator that turns u before a turning point of w asks this.
    """
    if not (math.isfinite(w1) and math.isfinite(w2)):
        return math.inf
    wd = 0.5 * (3.0 * w0 - 4.0 * w1 + w2)
    wdd = w0 - 2.0 * w1 + w2
    if wd * direction <= 0.0:
        return 0.0
    if wdd * direction >= 0.0:
        return math.inf
    return wd * wd / (2.0 * abs(wdd))
