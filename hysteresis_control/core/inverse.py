r"""Reference compensators: the exact Duhem model inverse and the open loop.

The other baselines have modules of their own: the exact inverses of Prandtl–Ishlinskii
(:mod:`.inverse_pi`) and backlash (:mod:`.inverse_backlash`), the gain-matched pass-through
(:mod:`.gain_matched`), and the inverse and mean slope of a given actuator
(:mod:`.actuator_baselines`).

``DuhemInverse`` knows α, c, B1 of :class:`~hysteresis_control.core.hysteresis.DuhemHysteresis`
and tracks the model state from the measured v. It is the upper bound for any learned inverse.

It solves (4.2) for u(k) each step, taking the branch that anticipates the turning points
of w (the case analysis is in :mod:`~hysteresis_control.core.duhem`), and predicts
v(k) from the model until the measurement replaces it.
"""

from __future__ import annotations

import math

from .compensator import Compensator, predicted_travel
from .duhem import duhem_branch_step, duhem_output

__all__ = ["DuhemInverse", "PassThrough"]


class PassThrough(Compensator):
    """u = w: the loop without compensator (fig. 2.2). Non-finite w holds the last valid u."""

    name = "none"

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.u = 0.0
        self.w = 0.0
        self.residual = 0.0

    def step(self, w: float) -> float:
        w = float(w)
        if math.isfinite(w):
            self.w = self.u = w
        return self.u

    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        """Record the residual w − v (nothing adapts: ``adapt`` is accepted for the interface)."""
        v = float(v)
        if math.isfinite(v):
            self.residual = self.w - v

    def diagnostics(self) -> dict:
        return {"residual": self.residual, "u": self.u, "diverged": False}

    def state_dict(self) -> dict:
        return {"kind": self.name, "u": self.u}

    def load_state_dict(self, state: dict) -> None:
        u = float(state.get("u", 0.0))
        if not math.isfinite(u):
            raise ValueError("non-finite u in state")
        self.u = u


class DuhemInverse(Compensator):
    """Exact inverse of the discrete Duhem model (4.2) with turning-point anticipation.

    Parameters
    ----------
    alpha, c, b1 : float
        The actuator's parameters (thesis: 1, 3.1635, 0.345).
    u0, v0 : float
        Initial state, as the actuator's.
    du_max : float
        Largest command change per step (protects against huge Δu near zero slopes).
    slope_min : float
        A branch whose |slope| is below this is treated as unavailable.
    anticipate : bool
        Use the turning-point rule (False: always the natural branch — shows the overshoot).
    margin, safety : float
        Reverse when the predicted travel <= (1 + safety) R(ζ) + margin. The quadratic travel
        predictor overestimates a sine's remaining rise by up to ~10 % at the switch point, and
        reversing early is free, so the default safety is 0.3.
    du_recover : float
        Largest |Δu| per step in the no-solution case: small steps keep the forward-Euler path
        close to R(ζ) (one big step raises v by more).
    """

    name = "duhem_inverse"

    def __init__(self, alpha: float = 1.0, c: float = 3.1635, b1: float = 0.345,
                 u0: float = 0.0, v0: float = 0.0, du_max: float = 0.1, slope_min: float = 1e-3,
                 anticipate: bool = True, margin: float = 1e-4, safety: float = 0.3,
                 du_recover: float = 0.01) -> None:
        self.alpha, self.c, self.b1 = float(alpha), float(c), float(b1)
        self.u0, self.v0 = float(u0), float(v0)
        self.du_max, self.slope_min = float(du_max), float(slope_min)
        self.anticipate, self.margin, self.safety = bool(anticipate), float(margin), float(safety)
        self.du_recover = float(du_recover)
        self.reset()

    def reset(self) -> None:
        self.u_prev, self.v_prev = self.u0, self.v0
        self.u = self.u0
        self.w_hist = [math.nan, math.nan, math.nan]
        self.latched = False
        self.branch = "natural"
        self.residual = 0.0
        self.w = 0.0
        self.n_infeasible = 0

    def step(self, w: float) -> float:
        w = float(w)
        if not math.isfinite(w):
            return self.u
        self.w = w
        self.w_hist = [w, self.w_hist[0], self.w_hist[1]]
        z = self.c * self.u_prev - self.v_prev
        d = w - self.v_prev
        travel = predicted_travel(*self.w_hist, 1.0 if d >= 0.0 else -1.0)
        du, self.branch, self.latched, _ = duhem_branch_step(
            d, z, self.alpha, self.c, self.b1, travel, self.latched, anticipate=self.anticipate,
            safety=self.safety, margin=self.margin, slope_min=self.slope_min,
            du_recover=self.du_recover)
        if self.branch == "infeasible":
            self.n_infeasible += 1
        du = max(-self.du_max, min(self.du_max, du))
        self.u = self.u_prev + du
        # open-loop model prediction; learn() replaces it with the measurement
        self._v_model = duhem_output(self.u, self.u_prev, self.v_prev, self.alpha, self.c,
                                     self.b1)
        return self.u

    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        """Track the model state from the measured v and the applied u (nothing adapts:
        ``adapt`` is accepted for the interface)."""
        v = float(v)
        if not math.isfinite(v):
            v = self._v_model if hasattr(self, "_v_model") else self.v_prev
        self.residual = self.w - v
        # The model state z = c·u − v must follow the command the actuator really applied.
        self.u_prev = float(u) if u is not None and math.isfinite(u) else self.u
        self.v_prev = v

    def diagnostics(self) -> dict:
        return {"residual": self.residual, "u": self.u, "branch": self.branch,
                "infeasible_steps": self.n_infeasible, "diverged": False}

    def state_dict(self) -> dict:
        return {"kind": self.name, "alpha": self.alpha, "c": self.c, "b1": self.b1,
                "u_prev": self.u_prev, "v_prev": self.v_prev}

    def load_state_dict(self, state: dict) -> None:
        vals = [float(state[k]) for k in ("u_prev", "v_prev")]
        if not all(math.isfinite(x) for x in vals):
            raise ValueError("non-finite state")
        self.u_prev, self.v_prev = vals
        self.u = self.u_prev
