r"""What a known actuator model gives a benchmark: its exact inverse and its mean slope.

* :func:`exact_inverse_for` — the upper bound of any learned compensator: Duhem →
  :class:`~hysteresis_control.core.inverse.DuhemInverse`, Prandtl–Ishlinskii →
  :class:`~hysteresis_control.core.inverse_pi.PrandtlIshlinskiiInverse`, backlash →
  :class:`~hysteresis_control.core.inverse_backlash.BacklashInverse`, each with the model's
  parameters and initial state.
* :func:`mean_slope` — the slope k of the model's average branch, the gain of
  :class:`~hysteresis_control.core.gain_matched.GainMatchedPassThrough`:

  - Duhem (4.1): g = v − c u obeys dg/du = B1 − c − α g on the rising branch and
    dg/du = B1 − c + α g on the falling one, so the branches approach v = c u ∓ (c − B1)/α,
    parallel to the anhysteretic line v = c u about which the loop is symmetric: k = c
    (α > 0); with α = 0 the model is v = B1 u, k = B1.
  - Prandtl–Ishlinskii: once |Δu| exceeds every radius all plays move with u, so
    k = p_0 + Σ w_i, the slope of the large loops.
  - Backlash: in contact v = m(u ∓ h), k = m.

  These are the large-amplitude limits; a smaller loop's least-squares slope is lower: for
  u = A sin t, 1.16 / 2.52 / 3.08 at A = 1 / 3 / 10 for the thesis's Duhem model (k = 3.16),
  1.63 / 1.94 / 1.99 for the default Prandtl–Ishlinskii (k = 2), so on small signals the
  fitted k̂ of :class:`~hysteresis_control.core.gain_matched.SlopeFit` is the fairer gain.

The guard of the actuator (command, slew and output limits) is not inverted.
"""

from __future__ import annotations

from functools import singledispatch

from .compensator import Compensator
from .hysteresis import Backlash, DuhemHysteresis, HystereticActuator, PrandtlIshlinskii
from .inverse import DuhemInverse
from .inverse_backlash import BacklashInverse
from .inverse_pi import PrandtlIshlinskiiInverse

__all__ = ["exact_inverse_for", "mean_slope"]


@singledispatch
def exact_inverse_for(actuator: HystereticActuator) -> Compensator:
    """The exact inverse compensator of ``actuator`` (module docstring); TypeError for a
    model without one."""
    raise TypeError(f"no exact inverse for {type(actuator).__name__}")


@exact_inverse_for.register
def _(actuator: DuhemHysteresis) -> Compensator:
    return DuhemInverse(actuator.alpha, actuator.c, actuator.b1, u0=actuator.u0, v0=actuator.v0)


@exact_inverse_for.register
def _(actuator: PrandtlIshlinskii) -> Compensator:
    return PrandtlIshlinskiiInverse(actuator.thresholds, actuator.weights, actuator.linear_gain)


@exact_inverse_for.register
def _(actuator: Backlash) -> Compensator:
    return BacklashInverse(actuator.width, actuator.slope, actuator.initial_contact, actuator.u0)


@singledispatch
def mean_slope(actuator: HystereticActuator) -> float:
    """Slope k of the average branch of ``actuator`` (module docstring); TypeError for an
    unknown model."""
    raise TypeError(f"no mean slope for {type(actuator).__name__}")


@mean_slope.register
def _(actuator: DuhemHysteresis) -> float:
    return actuator.c if actuator.alpha > 0.0 else actuator.b1


@mean_slope.register
def _(actuator: PrandtlIshlinskii) -> float:
    return actuator.linear_gain + float(actuator.weights.sum())


@mean_slope.register
def _(actuator: Backlash) -> float:
    return actuator.slope
