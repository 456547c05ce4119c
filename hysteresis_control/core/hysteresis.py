"""Hysteretic actuator models: v = H[u] (thesis eq. 2.1).

Every model is a small stateful step object: ``step(u)`` advances one sample and
returns v(k); ``run(u)`` maps a whole array through the same ``step``. Optional
command limits clamp u before it reaches the model (the actuator protects itself,
whatever its caller sends) and optional output limits clamp v (a saturating stage).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .duhem import duhem_output, one_sided_slope

__all__ = [
    "Limits",
    "Saturation",
    "HystereticActuator",
    "DuhemHysteresis",
    "Backlash",
    "PrandtlIshlinskii",
]


@dataclass(frozen=True)
class Limits:
    """A closed interval [low, high]; infinite bounds mean no limit."""

    low: float = -math.inf
    high: float = math.inf

    def __post_init__(self) -> None:
        if not self.low <= self.high:
            raise ValueError(f"limits need low <= high, got [{self.low}, {self.high}]")

    def clamp(self, x: float) -> float:
        return min(self.high, max(self.low, x))


class Saturation(enum.IntFlag):
    """Which limits of the actuator's guard were active at the last step (none: 0)."""

    COMMAND = 1
    """u(k) was beyond the command limits."""
    SLEW = 2
    """|u(k) − u(k−1)| was beyond the slew limit."""
    OUTPUT = 4
    """v(k) sat on an output limit."""


# The shell's state vector: command limits, slew limit, the last applied command, output
# limits, the saturation report; a model's own slots follow. One array, since a numba call
# costs per array argument.
_U_LOW, _U_HIGH, _SLEW, _U_APPLIED, _V_LOW, _V_HIGH, _SATURATION, _SHELL = range(8)
_AT_COMMAND, _AT_SLEW, _AT_OUTPUT = (float(f) for f in Saturation)


@njit(cache=True)
def _guard(x, u):
    """The command the model sees: u clamped to the command limits, then to the slew limit
    around the last applied command, which it becomes. Records which limit acted, and on
    which side, in the saturation slot (see :attr:`HystereticActuator.saturation`)."""
    limited = min(x[_U_HIGH], max(x[_U_LOW], u))
    flags = _AT_COMMAND if limited != u else 0.0
    side = u - limited
    last, slew = x[_U_APPLIED], x[_SLEW]
    applied = min(last + slew, max(last - slew, limited))
    if applied != limited:
        flags += _AT_SLEW
        side = side if side != 0.0 else limited - applied
    x[_U_APPLIED] = applied
    x[_SATURATION] = math.copysign(flags, side)
    return applied


@njit(cache=True)
def _note_output(x, v):
    """v(k), already clamped by the model; adds OUTPUT to the report when it sits on a limit."""
    if v >= x[_V_HIGH] or v <= x[_V_LOW]:
        flags = abs(x[_SATURATION]) + _AT_OUTPUT
        side = x[_SATURATION] if x[_SATURATION] != 0.0 else v - 0.5 * (x[_V_LOW] + x[_V_HIGH])
        x[_SATURATION] = math.copysign(flags, side)
    return v


def _slot(index: int, doc: str) -> property:
    def get(self) -> float:
        return self._x.item(index)

    def set_(self, value: float) -> None:
        self._x[index] = value
    return property(get, set_, doc=doc)


def _limits_slots(low: int, attr: str, doc: str) -> property:
    """A :class:`Limits` kept in ``attr`` and, for the kernels, as the slots ``low``,
    ``low + 1``."""
    def get(self) -> Limits:
        return getattr(self, attr)

    def set_(self, limits: Limits) -> None:
        setattr(self, attr, limits)
        self._x[low], self._x[low + 1] = limits.low, limits.high
    return property(get, set_, doc=doc)


class HystereticActuator:
    """Common shell: command limits, a slew limit and output limits around a model.

    ``slew_limit`` bounds |u(k) − u(k−1)| as a drive amplifier's slew rate does; it also
    keeps the forward-difference Duhem model (4.2) inside its stability region
    α|Δu| < 2, beyond which the discrete model (not the physics) diverges.

    A model implements ``_advance(u)`` on the guarded command, or overrides :meth:`step`
    with a numba kernel that calls :func:`_guard` first and :func:`_note_output` last
    (:class:`DuhemHysteresis`, on the simulator's hot path). Its own state lives in ``_x``
    after the shell's slots.

    After every step the guard reports which of its limits acted: :attr:`saturated` (the
    :class:`Saturation` flags) and :attr:`saturation` (the same as one signed number, for a
    hot loop or a Float64 topic).
    """

    _model_slots = 0

    def __init__(self, command_limits: Limits | None = None,
                 output_limits: Limits | None = None, slew_limit: float = math.inf) -> None:
        if not slew_limit > 0.0:
            raise ValueError(f"slew_limit must be > 0, got {slew_limit}")
        self._x = np.zeros(_SHELL + self._model_slots)
        self.command_limits = command_limits or Limits()
        self.output_limits = output_limits or Limits()
        self.slew_limit = float(slew_limit)

    slew_limit = _slot(_SLEW, "largest |u(k) − u(k−1)| (may be changed while running)")
    u_applied = _slot(_U_APPLIED, "the last command the model saw, after the limits")

    command_limits = _limits_slots(_U_LOW, "_command_limits", "limits on u, applied before the "
                                   "model sees it (may be replaced while running)")
    output_limits = _limits_slots(_V_LOW, "_output_limits", "limits on v (a saturating stage)")

    saturation = _slot(_SATURATION, "the limits active at the last step as one number: 0 none "
                       "(and after reset()), else ± the sum of the :class:`Saturation` flags, "
                       "+ when the upper limit (or the rising side of the slew limit) acted, "
                       "− the lower one")

    @property
    def saturated(self) -> Saturation:
        """The limits of the guard that acted at the last step (falsy when none did)."""
        return Saturation(int(abs(self.saturation)))

    def step(self, u: float) -> float:
        """Apply command u(k) (clamped to the limits) and return the actuator output v(k)."""
        return _note_output(self._x, self._advance(_guard(self._x, float(u))))

    def run(self, u: np.ndarray) -> np.ndarray:
        """Map a whole command sequence, sample by sample, through :meth:`step`."""
        return np.array([self.step(x) for x in np.asarray(u, dtype=float)])

    def _advance(self, u: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def reset(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


_ALPHA, _C, _B1, _U_PREV, _V_PREV = range(_SHELL, _SHELL + 5)


@njit(cache=True)
def _duhem_step(x, u):
    """(4.2) on the guarded command; v(k) clamped to the output limits."""
    u = _guard(x, u)
    v = duhem_output(u, x[_U_PREV], x[_V_PREV], x[_ALPHA], x[_C], x[_B1])
    v = _note_output(x, min(x[_V_HIGH], max(x[_V_LOW], v)))
    x[_U_PREV], x[_V_PREV] = u, v
    return v


class DuhemHysteresis(HystereticActuator):
    r"""Modified Duhem (Coleman–Hodgdon) hysteresis, discrete form (4.2).

    .. math::

        v(k) = v(k-1) + \alpha\,|u(k)-u(k-1)|\,\bigl(c\,u(k-1) - v(k-1)\bigr)
               + B_1\,\bigl(u(k)-u(k-1)\bigr)

    the forward-difference discretisation of :math:`\dot v = \alpha|\dot u|(cu-v) + B_1\dot u`
    (4.1). The thesis's values are :math:`\alpha=1, c=3.1635, B_1=0.345, v(0)=0`.

    The model is rate independent: v depends on the path of u, not on its speed,
    up to the O(|Δu|²) error of the forward difference.

    Parameters
    ----------
    alpha, c, b1 : float
        Shape parameters of (4.1).
    v0, u0 : float
        Initial output v(0) and the command u(0) it was reached with.
    command_limits, output_limits : Limits, optional
    """

    _model_slots = 5

    def __init__(self, alpha: float = 1.0, c: float = 3.1635, b1: float = 0.345,
                 v0: float = 0.0, u0: float = 0.0,
                 command_limits: Limits | None = None,
                 output_limits: Limits | None = None, slew_limit: float = math.inf) -> None:
        super().__init__(command_limits, output_limits, slew_limit)
        if alpha < 0.0:
            raise ValueError(f"alpha must be >= 0, got {alpha}")
        self.alpha, self.c, self.b1 = float(alpha), float(c), float(b1)
        self.v0, self.u0 = float(v0), float(u0)
        self.reset()

    alpha = _slot(_ALPHA, "α of (4.1)")
    c = _slot(_C, "c of (4.1)")
    b1 = _slot(_B1, "B1 of (4.1)")
    u_prev = _slot(_U_PREV, "u(k−1)")
    v_prev = _slot(_V_PREV, "v(k−1)")

    def reset(self) -> None:
        self.u_prev = self.u_applied = self.u0
        self.saturation = 0.0
        self.v_prev = self.output_limits.clamp(self.v0)

    def step(self, u: float) -> float:
        """Apply command u(k) (clamped to the limits) and return v(k) of (4.2)."""
        return _duhem_step(self._x, float(u))

    def sensitivity(self, du_sign: float) -> float:
        r"""One-sided slope :math:`\partial v(k)/\partial u(k)` of (4.2) for a move of sign
        ``du_sign``.

        :math:`\alpha\,\mathrm{sgn}(\Delta u)(c\,u(k-1)-v(k-1)) + B_1`; the two sides differ,
        and right after a reversal the slope of the new direction can be negative.
        """
        return one_sided_slope(self.c * self.u_prev - self.v_prev, math.copysign(1.0, du_sign),
                               self.alpha, self.b1)


class Backlash(HystereticActuator):
    r"""Gear backlash (play) with dead-band ``width`` and output ``slope`` m.

    .. math::

        v(k) = \max\Bigl(m\,(u(k) - \tfrac{w}{2}),\;
               \min\bigl(m\,(u(k) + \tfrac{w}{2}),\; v(k-1)\bigr)\Bigr)

    The output stays put while the input crosses the dead band and follows the
    input with slope m once the teeth are in contact.

    Parameters
    ----------
    width : float
        Total dead-band width in input units (>= 0).
    slope : float
        Output per input unit in contact (> 0).
    initial_contact : {"centre", "upper", "lower"}
        Where the teeth sit at u(0) = ``u0``: centred in the gap (v(0) = m·u0),
        in contact pushing up (v(0) = m(u0 − w/2)) or pushing down (v(0) = m(u0 + w/2)).
    """

    _CONTACT_OFFSET = {"centre": 0.0, "upper": -0.5, "lower": 0.5}

    def __init__(self, width: float = 0.2, slope: float = 1.0, initial_contact: str = "centre",
                 u0: float = 0.0, command_limits: Limits | None = None,
                 output_limits: Limits | None = None, slew_limit: float = math.inf) -> None:
        super().__init__(command_limits, output_limits, slew_limit)
        if width < 0.0 or slope <= 0.0:
            raise ValueError(f"backlash needs width >= 0 and slope > 0, got {width}, {slope}")
        if initial_contact not in self._CONTACT_OFFSET:
            raise ValueError(f"initial_contact must be one of {sorted(self._CONTACT_OFFSET)}, "
                             f"got {initial_contact!r}")
        self.width, self.slope = float(width), float(slope)
        self.initial_contact, self.u0 = initial_contact, float(u0)
        self.reset()

    def reset(self) -> None:
        self.u_applied, self.saturation = self.u0, 0.0
        offset = self._CONTACT_OFFSET[self.initial_contact] * self.width
        self.v_prev = self.output_limits.clamp(self.slope * (self.u0 + offset))

    def _advance(self, u: float) -> float:
        half = 0.5 * self.width
        v = self.output_limits.clamp(max(self.slope * (u - half),
                                         min(self.slope * (u + half), self.v_prev)))
        self.v_prev = v
        return v


class PrandtlIshlinskii(HystereticActuator):
    r"""Prandtl–Ishlinskii model: a weighted sum of play operators.

    .. math::

        v(k) = p_0\,u(k) + \sum_i w_i\, z_i(k),\qquad
        z_i(k) = \max\bigl(u(k) - r_i,\ \min(u(k) + r_i,\ z_i(k-1))\bigr)

    with thresholds r_i >= 0 and weights w_i. Rate independent and with the
    wipe-out property of Preisach-type models (section 1.3): a larger excursion
    erases the memory of all smaller ones inside it.
    """

    def __init__(self, thresholds=(0.0, 0.2, 0.4, 0.6, 0.8), weights=(1.0, 0.4, 0.3, 0.2, 0.1),
                 linear_gain: float = 0.0, command_limits: Limits | None = None,
                 output_limits: Limits | None = None, slew_limit: float = math.inf) -> None:
        super().__init__(command_limits, output_limits, slew_limit)
        self.thresholds = np.asarray(thresholds, dtype=float)
        self.weights = np.asarray(weights, dtype=float)
        if self.thresholds.shape != self.weights.shape or self.thresholds.ndim != 1:
            raise ValueError("thresholds and weights must be 1-D and of equal length")
        if np.any(self.thresholds < 0.0):
            raise ValueError("play thresholds must be >= 0")
        self.linear_gain = float(linear_gain)
        self.reset()

    def reset(self) -> None:
        self.u_applied, self.saturation = 0.0, 0.0
        self.z = np.zeros_like(self.thresholds)

    def _advance(self, u: float) -> float:
        self.z = np.clip(self.z, u - self.thresholds, u + self.thresholds)
        return self.output_limits.clamp(self.linear_gain * u + float(self.weights @ self.z))
