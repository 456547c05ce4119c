"""Hysteretic actuator models: v = H[u] (thesis eq. 2.1).

Every model is a small stateful step object: ``step(u)`` advances one sample and
returns v(k); ``run(u)`` maps a whole array through the same ``step``. Optional
command limits clamp u before it reaches the model (the actuator protects itself,
whatever its caller sends) and optional output limits clamp v (a saturating stage).

An actuator's numbers live in one named record (:data:`GUARD`, extended by :data:`DUHEM`;
see :mod:`~hysteresis_control.core.records`) that its attributes and its kernels read and
write by field name.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .duhem import duhem_output, one_sided_slope
from .records import field, field_views, kernel_argument, record

__all__ = [
    "Limits",
    "Saturation",
    "HystereticActuator",
    "DuhemHysteresis",
    "Backlash",
    "PrandtlIshlinskii",
    "GUARD",
    "DUHEM",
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


#: The guard's record: command limits [u_low, u_high], the slew limit, the last applied
#: command, output limits [v_low, v_high] and the saturation report. A model with a kernel
#: extends it with its own fields, so that its whole state reaches the kernel as one argument
#: (a numba call costs per argument).
GUARD = np.dtype([
    ("u_low", "f8"), ("u_high", "f8"), ("slew_limit", "f8"), ("u_applied", "f8"),
    ("v_low", "f8"), ("v_high", "f8"), ("saturation", "f8"),
])
_AT_COMMAND, _AT_SLEW, _AT_OUTPUT = (float(f) for f in Saturation)


@njit(cache=True)
def _guard(st, u):
    """The command the model sees: u clamped to the command limits, then to the slew limit
    around the last applied command, which it becomes. Records which limit acted, and on
    which side, in ``st.saturation`` (see :attr:`HystereticActuator.saturation`).

    ``st`` is a :data:`GUARD` record or one that extends it (:data:`DUHEM`)."""
    limited = min(st.u_high, max(st.u_low, u))
    flags = _AT_COMMAND if limited != u else 0.0
    side = u - limited
    last, slew = st.u_applied, st.slew_limit
    applied = min(last + slew, max(last - slew, limited))
    if applied != limited:
        flags += _AT_SLEW
        side = side if side != 0.0 else limited - applied
    st.u_applied = applied
    st.saturation = math.copysign(flags, side)
    return applied


@njit(cache=True)
def _note_output(st, v):
    """v(k), already clamped by the model; adds OUTPUT to the report when it sits on a limit."""
    if v >= st.v_high or v <= st.v_low:
        flags = abs(st.saturation) + _AT_OUTPUT
        side = st.saturation if st.saturation != 0.0 else v - 0.5 * (st.v_low + st.v_high)
        st.saturation = math.copysign(flags, side)
    return v


@njit(cache=True)
def _guard_words(words, u):
    """:func:`_guard` for a model stepped in Python, on its :data:`GUARD` record's words."""
    return _guard(words.view(GUARD)[0], u)


@njit(cache=True)
def _note_output_words(words, v):
    """:func:`_note_output` for a model stepped in Python, on its :data:`GUARD` record's words."""
    return _note_output(words.view(GUARD)[0], v)


class _LimitsFields:
    """A :class:`Limits`, kept as given and, for the kernels, as the record's fields
    ``prefix_low`` and ``prefix_high``."""

    def __init__(self, prefix: str, doc: str) -> None:
        self.low, self.high = field(name=f"{prefix}_low"), field(name=f"{prefix}_high")
        self.__doc__ = doc

    def __set_name__(self, owner: type, name: str) -> None:
        self.attr = "_" + name

    def __get__(self, obj, objtype=None):
        return self if obj is None else getattr(obj, self.attr)

    def __set__(self, obj, limits: Limits) -> None:
        setattr(obj, self.attr, limits)
        self.low.__set__(obj, limits.low)
        self.high.__set__(obj, limits.high)


class HystereticActuator:
    """Common shell: command limits, a slew limit and output limits around a model.

    ``slew_limit`` bounds |u(k) − u(k−1)| as a drive amplifier's slew rate does; it also
    keeps the forward-difference Duhem model (4.2) inside its stability region
    α|Δu| < 2, beyond which the discrete model (not the physics) diverges.

    A model implements ``_advance(u)`` on the guarded command, or overrides :meth:`step`
    with a numba kernel that calls :func:`_guard` first and :func:`_note_output` last
    (:class:`DuhemHysteresis`, on the simulator's hot path). Such a model keeps its own state
    in the same record, after the guard's fields (:data:`DUHEM`), and names the record's dtype
    in ``_record``.

    After every step the guard reports which of its limits acted: :attr:`saturated` (the
    :class:`Saturation` flags) and :attr:`saturation` (the same as one signed number, for a
    hot loop or a Float64 topic).
    """

    _record = GUARD

    def __init__(self, command_limits: Limits | None = None,
                 output_limits: Limits | None = None, slew_limit: float = math.inf) -> None:
        if not slew_limit > 0.0:
            raise ValueError(f"slew_limit must be > 0, got {slew_limit}")
        self._state = record(self._record)
        self._words = kernel_argument(self._state)
        self._fields = field_views(self._state)   # what the fields below read and write
        self.command_limits = command_limits or Limits()
        self.output_limits = output_limits or Limits()
        self.slew_limit = float(slew_limit)

    slew_limit = field("largest |u(k) − u(k−1)| (may be changed while running)")
    u_applied = field("the last command the model saw, after the limits")

    command_limits = _LimitsFields("u", "limits on u, applied before the model sees it (may be "
                                   "replaced while running)")
    output_limits = _LimitsFields("v", "limits on v (a saturating stage)")

    saturation = field("the limits active at the last step as one number: 0 none (and after "
                       "reset()), else ± the sum of the :class:`Saturation` flags, + when the "
                       "upper limit (or the rising side of the slew limit) acted, − the lower "
                       "one")

    @property
    def saturated(self) -> Saturation:
        """The limits of the guard that acted at the last step (falsy when none did)."""
        return Saturation(int(abs(self.saturation)))

    def step(self, u: float) -> float:
        """Apply command u(k) (clamped to the limits) and return the actuator output v(k)."""
        return _note_output_words(self._words, self._advance(_guard_words(self._words, float(u))))

    def run(self, u: np.ndarray) -> np.ndarray:
        """Map a whole command sequence, sample by sample, through :meth:`step`."""
        return np.array([self.step(x) for x in np.asarray(u, dtype=float)])

    def _advance(self, u: float) -> float:  # pragma: no cover - abstract
        raise NotImplementedError

    def reset(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


#: The Duhem actuator's record: the :data:`GUARD` fields, then α, c, B1 of (4.1) and the
#: state u(k−1), v(k−1) of (4.2).
DUHEM = np.dtype(GUARD.descr + [
    ("alpha", "f8"), ("c", "f8"), ("b1", "f8"), ("u_prev", "f8"), ("v_prev", "f8"),
])


@njit(cache=True)
def _duhem_step(words, u):
    """(4.2) on the guarded command; v(k) clamped to the output limits."""
    st = words.view(DUHEM)[0]
    u = _guard(st, u)
    v = duhem_output(u, st.u_prev, st.v_prev, st.alpha, st.c, st.b1)
    v = _note_output(st, min(st.v_high, max(st.v_low, v)))
    st.u_prev, st.v_prev = u, v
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

    _record = DUHEM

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

    alpha = field("α of (4.1)")
    c = field("c of (4.1)")
    b1 = field("B1 of (4.1)")
    u_prev = field("u(k−1) of (4.2)")
    v_prev = field("v(k−1) of (4.2)")

    def reset(self) -> None:
        self.u_prev = self.u_applied = self.u0
        self.saturation = 0.0
        self.v_prev = self.output_limits.clamp(self.v0)

    def step(self, u: float) -> float:
        """Apply command u(k) (clamped to the limits) and return v(k) of (4.2)."""
        return _duhem_step(self._words, float(u))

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
