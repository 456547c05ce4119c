r"""The thesis's §5.2 structure: a DRNN compensator trained through a DRNN identifier (fig. 5.2).

Two networks run side by side:

* the identifier DRNNI (:class:`~hysteresis_control.core.drnn.DRNNIdentifier`, fixed input
  weights, §4.4) learns y_m(k) ≈ v(k) from [u(k), v(k−1), bias] on e_m = v(k) − y_m(k);
* the compensator DRNNC (:class:`~hysteresis_control.core.drnn.DiagonalRecurrentNet`,
  3 × n_h × 1) gives u(k) = O(k) from I(k) = [w(k), v(k−1), bias] (fig. 5.3's inputs).

The compensator's weights follow (5.9) with the sensitivity of the identifier (5.25),
y_s(k) = Σ_j *W^o_j f'(*S_j(k)) *W^I_1j:

.. math::

    W^o_j \mathrel{+}= \eta\, y_s\, e(k)\, X_j,\qquad
    W^I_{ij} \mathrel{+}= \eta\, y_s\, e(k)\, W^o_j Q_{ij},\qquad e(k) = w(k) - v(k)

with the normalised rate η = μ / (ε + y_s² ‖∂O/∂W‖²), (5.10)'s bound scaled by μ/2, so that
0 < μ < 2 keeps ΔV < 0. The identifier's y_s is one smooth derivative: it cannot tell the
two sides of a reversal apart, which is why the default compensator
(:mod:`~hysteresis_control.core.model_free`) uses a one-sided identifier instead.
"""

from __future__ import annotations

import math

import numpy as np

from .compensator import Compensator
from .drnn import DiagonalRecurrentNet, DRNNIdentifier, normalised_rate

__all__ = ["IdentifierDRNNCompensator"]


class IdentifierDRNNCompensator(Compensator):
    """DRNNC trained by (5.9) with y_s from a DRNNI (5.25): fig. 5.2.

    Parameters
    ----------
    n_hidden : int
        Hidden neurons of the compensator (thesis: 7).
    identifier_hidden : int
        Hidden neurons of the identifier (thesis: 5).
    theta : float
        Θ of the identifier's fixed input weights (4.39), >= max |u|, |v|.
    mu, identifier_mu : float
        Normalised steps of the compensator and the identifier, in (0, 2).
    init_weight : float
        Uniform initial weight of the compensator (thesis: 1e-5).
    weight_limit : float
        Projection bound of every compensator weight, > 0.
    command_limit : float
        |u| is clipped to this, > 0.
    du_max : float
        Largest command change per step, > 0.
    diverge_residual, diverge_steps : float, int
        Run-away test: |e| above ``diverge_residual`` × the range of w for more than
        ``diverge_steps`` consecutive steps raises ``diverged``.
    y_s_min, y_s_max : float
        The identifier's y_s is held in this range, 0 < y_s_min <= y_s_max.
    """

    name = "drnn"
    learning_rule = "identifier"

    def __init__(self, n_hidden: int = 7, identifier_hidden: int = 5, theta: float = 4.0,
                 mu: float = 0.5, identifier_mu: float = 1.6, init_weight: float = 1e-5,
                 weight_limit: float = 100.0, command_limit: float = 1e3, du_max: float = 0.1,
                 diverge_residual: float = 0.5, diverge_steps: int = 200, bias: float = 1.0,
                 eps: float = 1e-9, y_s_min: float = 0.1, y_s_max: float = 10.0) -> None:
        for name, value in (("mu", mu), ("identifier_mu", identifier_mu)):
            if not 0.0 < value < 2.0:
                raise ValueError(f"{name} = {value!r} is outside (0, 2) required for ΔV < 0")
        self.net = DiagonalRecurrentNet(3, n_hidden, init_weight, weight_limit=weight_limit)
        self.identifier = DRNNIdentifier("fixed", identifier_hidden, theta=theta,
                                         learning_rate="normalised", mu=identifier_mu,
                                         spread_input_weights=True)
        self.mu, self.eps, self.bias = float(mu), float(eps), float(bias)
        if not 0.0 < y_s_min <= y_s_max:
            raise ValueError(f"need 0 < y_s_min <= y_s_max, got {y_s_min!r}, {y_s_max!r}")
        self.y_s_min, self.y_s_max = float(y_s_min), float(y_s_max)
        self.command_limit, self.du_max = float(command_limit), float(du_max)
        self.diverge_residual, self.diverge_steps = float(diverge_residual), int(diverge_steps)
        self.reset()

    def reset(self) -> None:
        self.net.reset()
        self.identifier.reset()
        self.v_prev = 0.0
        self.u = 0.0
        self.w = math.nan
        self.residual = 0.0
        self.y_s = 1.0
        self.w_range = [math.inf, -math.inf]
        self.n_large = 0
        self.diverged = False
        self.diverge_reason = ""

    def step(self, w: float) -> float:
        w = float(w)
        if not math.isfinite(w):
            self.w = math.nan
            return self.u
        self.w = w
        self.w_range = [min(self.w_range[0], w), max(self.w_range[1], w)]
        o = self.net.forward([w, self.v_prev, self.bias])
        if not math.isfinite(o):      # bounded weights make it rare; never pass it on
            self.net.reset_state()
            self.diverged, self.diverge_reason = True, f"non-finite network output {o!r}"
            return self.u
        # the move is bounded, as for every DRNN rule: a weight jump must not become a
        # command jump the actuator (or its discrete model) cannot take
        o = min(self.u + self.du_max, max(self.u - self.du_max, o))
        self.u = min(self.command_limit, max(-self.command_limit, o))
        return self.u

    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        v = float(v)
        if not math.isfinite(v):
            return
        applied = float(u) if u is not None and math.isfinite(u) else self.u
        if adapt:
            self.identifier.predict(applied)
            self.identifier.learn(v)                       # (4.3) on e_m = v − y_m
        else:
            self.identifier.v_prev = v
        if math.isfinite(self.w):
            e = self.w - v
            self.residual = e
            if adapt:
                # (5.25), held in [y_s_min, y_s_max]: an untrained identifier's y_s ≈ 0 would
                # make the normalised rate ~1/ε, and its smooth derivative cannot carry the
                # negative one-sided slopes anyway
                self.y_s = min(self.y_s_max, max(self.y_s_min, self.identifier.sensitivity()))
                go, gi = self.net.grad_norm_sq()
                eta = normalised_rate(self.mu, go + gi, self.y_s, self.eps)
                self.net.update(e, eta, eta, y_s=self.y_s)  # (5.9a/b)
                self._monitor(e)
            self.w = math.nan
        self.v_prev = v

    def _monitor(self, e: float) -> None:
        span = self.w_range[1] - self.w_range[0]
        large = span > 1e-3 and abs(e) > self.diverge_residual * span
        self.n_large = self.n_large + 1 if large else 0
        if self.n_large > self.diverge_steps:
            self.diverged = True
            self.diverge_reason = (f"|w − v| = {abs(e):.3g} above {self.diverge_residual:g} × "
                                   f"{span:.3g} for {self.n_large} steps")

    def diagnostics(self) -> dict:
        return {"residual": self.residual, "u": self.u, "diverged": self.diverged,
                "y_s": self.y_s, "identification_error": self.identifier.error}

    def state_dict(self) -> dict:
        d = {f"compensator.{k}": v for k, v in self.net.state_dict().items()}
        d.update({f"identifier.{k}": v for k, v in self.identifier.net.state_dict().items()})
        d["memory"] = np.array([self.v_prev, self.u])
        return d

    def load_state_dict(self, state: dict) -> None:
        for prefix, net in (("compensator.", self.net), ("identifier.", self.identifier.net)):
            net.load_state_dict({k[len(prefix):]: v for k, v in state.items()
                                 if k.startswith(prefix)})
        mem = np.array(state.get("memory", (0.0, 0.0)), dtype=float)
        if mem.shape != (2,) or not np.all(np.isfinite(mem)):
            raise ValueError(f"memory must be 2 finite values, got {mem!r}")
        self.v_prev, self.u = (float(x) for x in mem)
        self.identifier.v_prev = self.v_prev
