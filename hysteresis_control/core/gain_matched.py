r"""The fair uncompensated baseline: u = w / k̂, with k̂ the actuator's mean slope.

An exact inverse makes v = w, a loop gain of 1 from w to v; plain pass-through (u = w) leaves
the hysteresis' mean slope k in the loop (c ≈ 3.16 for the thesis's Duhem model), so a
controller tuned for one is mistuned for the other. Dividing by k̂ gives the uncompensated
loop the gain of the compensated one: what is left is the hysteresis itself.

k̂ is given, or fitted on line by :class:`SlopeFit`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from .held_command import HeldCommandCompensator, finite_state

__all__ = ["SlopeFit", "GainMatchedPassThrough"]


@dataclass
class SlopeFit:
    r"""Least-squares slope of v against u over the run so far, each sample weighted by |Δu|.

    .. math::

        \hat k = \mathrm{clamp}\Bigl(\frac{S_{uv} + \lambda_0 k_0}{S_{uu} + \lambda_0},
                 k_\min, k_\max\Bigr),\qquad
        S_{uv} = \sum_k \omega_k (u_k - \bar u)(v_k - \bar v),\quad
        S_{uu} = \sum_k \omega_k (u_k - \bar u)^2,\quad \omega_k = |u_k - u_{k-1}|

    with ū, v̄ the ω-weighted means (the intercept is fitted too). Weighting by the travel of u
    makes the fit rate independent like the hysteresis it measures — a loop traversed slowly
    counts as much as one traversed fast — and leaves it untouched while u rests (a dwell adds
    nothing, so nothing drifts). The prior k_0 with weight λ_0 (units of u³) holds k̂ until the
    data outweigh it; the clamp bounds it. Updated by West's weighted form of Welford's
    recursion (numerically stable over long runs).

    For a symmetric periodic u of growing amplitude, k̂ tends to the slope of the models'
    average branch (:func:`~hysteresis_control.core.actuator_baselines.mean_slope`).

    Attributes
    ----------
    travel : float
        Σ ω_k, the total |Δu| seen.
    mean_u, mean_v : float
        ū, v̄.
    s_uu, s_uv : float
        S_uu, S_uv.
    """

    travel: float = 0.0
    mean_u: float = 0.0
    mean_v: float = 0.0
    s_uu: float = 0.0
    s_uv: float = 0.0

    def add(self, u: float, v: float, weight: float) -> None:
        """One sample (u_k, v_k) of weight ω_k >= 0; one that would overflow a sum is left out."""
        if not weight > 0.0:
            return
        travel = self.travel + weight
        share = weight / travel
        du = u - self.mean_u
        mean_u, mean_v = self.mean_u + share * du, self.mean_v + share * (v - self.mean_v)
        s_uu, s_uv = self.s_uu + weight * du * (u - mean_u), self.s_uv + weight * du * (v - mean_v)
        if all(map(math.isfinite, (travel, mean_u, mean_v, s_uu, s_uv))):
            self.travel, self.mean_u, self.mean_v = travel, mean_u, mean_v
            self.s_uu, self.s_uv = s_uu, s_uv

    def slope(self, prior: float, prior_weight: float, low: float, high: float) -> float:
        """k̂ (class docstring)."""
        return min(high, max(low, (self.s_uv + prior_weight * prior) / (self.s_uu + prior_weight)))


class GainMatchedPassThrough(HeldCommandCompensator):
    """u = w / k̂: the uncompensated loop at the gain of an exact inverse (module doc).

    Parameters
    ----------
    slope : float or None
        k̂ > 0, fixed; None: fitted on line by :class:`SlopeFit`.
    initial_slope, prior_weight : float
        k_0 > 0 and λ_0 > 0 of the fit: k̂ before the data outweigh it (1: plain pass-through).
    slope_bounds : (float, float)
        k_min, k_max of the fit, 0 < k_min <= k_0 <= k_max.

    Attributes
    ----------
    fit : SlopeFit or None
        The on-line fit (None with a fixed slope).
    u_prev : float
        The last applied command, whose change weights the next sample.
    """

    name = "gain_matched"

    def __init__(self, slope: float | None = None, initial_slope: float = 1.0,
                 prior_weight: float = 1e-3,
                 slope_bounds: tuple[float, float] = (1e-3, 1e3)) -> None:
        super().__init__(u0=0.0)
        low, high = (float(b) for b in slope_bounds)
        if slope is not None and not (slope > 0.0 and math.isfinite(slope)):
            raise ValueError(f"slope must be finite and > 0 (None: estimated), got {slope!r}")
        if not 0.0 < low <= initial_slope <= high < math.inf or not prior_weight > 0.0:
            raise ValueError("need 0 < k_min <= initial_slope <= k_max < inf and prior_weight > 0, "
                             f"got {slope_bounds}, {initial_slope}, {prior_weight}")
        self.fixed_slope = None if slope is None else float(slope)
        self.initial_slope, self.prior_weight = float(initial_slope), float(prior_weight)
        self.slope_bounds = (low, high)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.u_prev = self.u0
        self.fit = None if self.fixed_slope is not None else SlopeFit()

    @property
    def slope(self) -> float:
        """k̂: the fixed slope, or the fit's current estimate."""
        if self.fit is None:
            return self.fixed_slope
        return self.fit.slope(self.initial_slope, self.prior_weight, *self.slope_bounds)

    def _command(self, w: float) -> float:
        return w / self.slope

    def _observe(self, v: float | None, u: float, adapt: bool) -> None:
        if adapt and v is not None and self.fit is not None:
            self.fit.add(u, v, abs(u - self.u_prev))
        self.u_prev = u

    def diagnostics(self) -> dict:
        return {**super().diagnostics(), "slope": self.slope}

    def state_dict(self) -> dict:
        fit = {} if self.fit is None else {"fit": asdict(self.fit)}
        return {"kind": self.name, "u": self.u, "u_prev": self.u_prev, **fit}

    def load_state_dict(self, state: dict) -> None:
        u, u_prev = finite_state(state, ("u", "u_prev"))
        if self.fit is not None:
            names = [f.name for f in fields(SlopeFit)]
            fit = SlopeFit(*finite_state(state.get("fit", {}), names))
            if fit.travel < 0.0 or fit.s_uu < 0.0:
                raise ValueError(f"a fit needs travel >= 0 and S_uu >= 0, got {fit}")
            self.fit = fit
        self.u, self.u_prev = u, u_prev
