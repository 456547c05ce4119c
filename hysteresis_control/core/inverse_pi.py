r"""The exact inverse of the Prandtl–Ishlinskii operator (Krejčí & Kuhnen 2001): a PI operator.

The package's operator (:class:`~hysteresis_control.core.hysteresis.PrandtlIshlinskii`) is

.. math::

    v = P[u] = p_0 u + \sum_i w_i F_{r_i}[u],\qquad
    F_r[u](k) = \max\bigl(u(k) - r,\ \min(u(k) + r,\ F_r[u](k-1))\bigr),\quad F_r[u](0) = 0.

Merge equal radii and the linear term (F_0[u] = u) into distinct radii
0 = r_0 < r_1 < … < r_n with weights a_0 = p_0 + Σ_{r_i = 0} w_i, a_j, and let
A_i = a_0 + … + a_i. When every A_i > 0 (P strictly increasing), P is invertible and
(P. Krejčí, K. Kuhnen, "Inverse control of systems with hysteresis and creep",
IEE Proc. Control Theory Appl. 148(3), 2001)

.. math::

    u = P^{-1}[v] = \sum_i \hat a_i F_{\hat r_i}[v],\qquad
    \hat r_i = \sum_{j \le i} a_j (r_i - r_j),\qquad
    \hat a_0 = \frac{1}{a_0},\quad \hat a_i = -\frac{a_i}{A_i A_{i-1}}.

r̂_i is the initial loading curve of P at r_i (F_{r̂_i}[P[u]] = A_i F_{r_i}[u] +
Σ_{j>i} a_j F_{r_j}[u]), and Σ â_i = 1/A_n, the reciprocal of the large-amplitude slope.
With the forward plays at rest at 0 (the package's reset) the inverse plays start at 0 too.

The inverse's plays follow the measured output v(k), not the target w(k): v = P[u_applied],
so P^{-1}[v] is the command the actuator really applied, whether or not it clamped ours. The
operator is exact in discrete time: between samples u, and so v, is monotone, and a play of a
monotone stretch depends only on its end points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from .held_command import HeldCommandCompensator, finite_state

__all__ = ["InversePI", "inverse_pi_operator", "PrandtlIshlinskiiInverse"]


@dataclass(frozen=True)
class InversePI:
    """The inverse operator u = Σ â_i F_{r̂_i}[v]: radii r̂ (ascending, r̂_0 = 0) and weights â."""

    radii: np.ndarray
    weights: np.ndarray


def inverse_pi_operator(thresholds: Sequence[float], weights: Sequence[float],
                        linear_gain: float = 0.0) -> InversePI:
    """Radii r̂_i and weights â_i of P^{-1} (module docstring) for P's r_i, w_i and p_0.

    Raises ValueError when P is not invertible: some A_i <= 0 (a_0 = 0 is backlash-like: no
    radius-0 play and no linear gain, so v does not move right after a reversal).
    """
    r = np.asarray(thresholds, dtype=float)
    w = np.asarray(weights, dtype=float)
    if r.shape != w.shape or r.ndim != 1:
        raise ValueError("thresholds and weights must be 1-D and of equal length")
    if np.any(r < 0.0) or not np.all(np.isfinite(r)) or not np.all(np.isfinite(w)):
        raise ValueError("play thresholds must be finite and >= 0, weights finite")
    radii, which = np.unique(np.concatenate(([0.0], r)), return_inverse=True)
    a = np.zeros_like(radii)
    np.add.at(a, which, np.concatenate(([float(linear_gain)], w)))
    loading = np.cumsum(a)  # A_i
    if not np.all(loading > 0.0):
        raise ValueError(f"the Prandtl-Ishlinskii operator is not invertible: the partial sums "
                         f"A_i of the weights by radius must all be > 0, got {loading.tolist()} "
                         "(A_0 is the weight of the radius-0 play plus the linear gain)")
    inv_radii = loading * radii - np.cumsum(a * radii)
    inv_weights = np.empty_like(a)
    inv_weights[0] = 1.0 / a[0]
    inv_weights[1:] = -a[1:] / (loading[1:] * loading[:-1])
    return InversePI(inv_radii, inv_weights)


@njit(cache=True)
def _inverse_plays(plays, radii, weights, v, commit):
    """Σ â_i F_{r̂_i}[v](k) from the plays F_{r̂_i}[v](k−1); stores the new plays if ``commit``."""
    u = 0.0
    for i in range(plays.size):
        play = min(v + radii[i], max(v - radii[i], plays[i]))
        if commit:
            plays[i] = play
        u += weights[i] * play
    return u


class PrandtlIshlinskiiInverse(HeldCommandCompensator):
    """u = P^{-1}[w]: the exact inverse of a :class:`PrandtlIshlinskii` actuator (module doc).

    Parameters
    ----------
    thresholds, weights, linear_gain :
        The actuator's play radii r_i, weights w_i and linear gain p_0.

    Attributes
    ----------
    operator : InversePI
        r̂_i, â_i.
    plays : numpy.ndarray
        The inverse plays F_{r̂_i}[v](k−1), driven by the measured output.
    """

    name = "pi_inverse"

    def __init__(self, thresholds: Sequence[float] = (0.0, 0.2, 0.4, 0.6, 0.8),
                 weights: Sequence[float] = (1.0, 0.4, 0.3, 0.2, 0.1),
                 linear_gain: float = 0.0) -> None:
        super().__init__(u0=0.0)
        self.operator = inverse_pi_operator(thresholds, weights, linear_gain)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.plays = np.zeros_like(self.operator.radii)

    def _command(self, w: float) -> float:
        return _inverse_plays(self.plays, self.operator.radii, self.operator.weights, w, False)

    def _observe(self, v: float | None, u: float, adapt: bool) -> None:
        # Unmeasured: assume the command reached its target.
        _inverse_plays(self.plays, self.operator.radii, self.operator.weights,
                       self.w if v is None else v, True)

    def state_dict(self) -> dict:
        return {"kind": self.name, "u": self.u, "plays": self.plays.tolist()}

    def load_state_dict(self, state: dict) -> None:
        plays = np.asarray(state.get("plays", ()), dtype=float)
        if plays.shape != self.plays.shape or not np.all(np.isfinite(plays)):
            raise ValueError(f"plays must be {self.plays.size} finite numbers, "
                             f"got {plays.tolist()}")
        (self.u,) = finite_state(state, ("u",))
        self.plays = plays
