r"""Hysteresis inverse compensators: the interface, and the DRNN compensator of chapter 5.

Compensator interface
---------------------
One loop step k (DESIGN.md, section 6.4)::

    u = comp.step(w)      # w(k) -> u(k); uses only w(k) and what learn() stored (v(k-1), ...)
    v = actuator.step(u)
    comp.learn(v)         # v(k): adapt from e(k) = w(k) - v(k), store v(k) for step k+1

plus ``reset()``, ``diagnostics() -> dict`` (always has ``residual`` = w(k) − v(k), ``u`` and
``diverged``), ``state_dict() -> dict`` (JSON-able) and ``load_state_dict(d)`` (raises
ValueError on a wrong size or non-finite values). A non-finite w holds the last valid u; a
non-finite v is not learned from. No method ever returns NaN.

DRNNCompensator (DRNNC, fig. 5.3)
---------------------------------
Inputs I(k) = [w(k), v(k−1), bias] (optionally the trend w(k) − w(k−1), scaled), 3×7×1 by default,
u(k) = O(k). Two learning rules:

``learning_rule="thesis"`` — (5.34) with the fixed rate (5.33): W^o += η̄ e X,
W^I += η̄ e W^o Q, e = w − v. It drops the sensitivity y_s of (5.9) (assumes y_s = +1) — see
DESIGN.md for why it fails at the turning points and for A >= 3.

``learning_rule="normalised"`` (default) — (5.9) with the normalised rate
η_k = μ / (ε + y_s² ‖∂O/∂W‖²), i.e. (5.10)'s bound times μ/2, so 0 < μ < 2 keeps ΔV < 0 and
μ = 1 removes the linearised error in one step. Equivalently, the weights move along ∂O/∂W so
that O changes by μ δu*, where δu* = d / y_s is the command change that the one-sided
actuator slope predicts will bring v onto the next target. Three details make it work:

1. **One-sided sensitivity.** For the Duhem class, Δv = (α s z + B1) Δu for a move of sign s,
   z = c u − v (see :meth:`DuhemHysteresis.sensitivity`). The slopes are estimated on line by
   recursive least squares on the linear-in-parameters form of (4.2),
   Δv = p1 |Δu| u(k−1) − p2 |Δu| v(k−1) + p3 Δu, p = (αc, α, B1) — no identifier network, no
   prior knowledge (``sensitivity="model"`` plugs in known α, c, B1 instead).
2. **Branch choice with anticipation.** y_s is the slope of the direction actually chosen by
   :func:`duhem_branch_step`: the natural branch, the *reversal* branch (negative y_s: u turns
   back early while w still rises, so z reaches B1/α just as w peaks — the overshoot the thesis
   rule shows at every turning point), or, when v cannot move towards w, a bounded recovery
   move. The turning point is predicted from the trend of w (ẇ²/2|ẅ| from the last 3 samples).
3. **One-step prediction of the target**: d = ŵ(k+1) − v(k), ŵ(k+1) = 2w(k) − w(k−1), which
   removes the one-sample lag of a pure error-driven update.

Boundedness: every weight is projected onto [−weight_limit, weight_limit] after each update,
|δu*| <= du_max per step, and u is clipped to ``command_limit``. ``diagnostics()['diverged']``
is raised when a weight sits on the projection bound, the residual stays above
``diverge_residual`` × the range of w seen so far for ``diverge_steps`` steps, or the net output
went non-finite; the flag is sticky until reset().
"""

from __future__ import annotations

import abc
import math

import numpy as np
from numba import njit

from .drnn import (DiagonalRecurrentNet, drnn_forward, drnn_grad_norm_sq, drnn_update,
                   lr_compensator_thesis, normalised_rate)

__all__ = ["Compensator", "DRNNCompensator", "duhem_branch_step", "reversal_rise",
           "predicted_travel", "SlopeEstimator"]


class Compensator(abc.ABC):
    """Hysteresis inverse compensator: w(k) -> u(k), learning from the measured v(k)."""

    name = "compensator"

    @abc.abstractmethod
    def step(self, w: float) -> float:
        """u(k) for the desired actuator output w(k)."""

    @abc.abstractmethod
    def learn(self, v: float) -> None:
        """Adapt from the actuator output v(k) that followed the last step()."""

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


# ----------------------------------------------------------------------------- Duhem branch logic
@njit(cache=True)
def reversal_rise(zeta: float, alpha: float, c: float, b1: float) -> float:
    """R(ζ) = (ζ − B1/α) − (c/α) ln((αζ + c − B1)/c): rise of v on the reversal branch while
    ζ = s·z falls from ``zeta`` to B1/α (the integral of dv/dζ = (αζ − B1)/(αζ + c − B1))."""
    if alpha <= 0.0 or c <= 0.0:
        return 0.0
    z0 = b1 / alpha
    if zeta <= z0:
        return 0.0
    arg = (alpha * zeta + c - b1) / c
    return (zeta - z0) - (c / alpha) * math.log(arg) if arg > 0.0 else 0.0


@njit(cache=True)
def predicted_travel(w0: float, w1: float, w2: float, direction: float) -> float:
    """Remaining travel of w in ``direction`` before it turns: ẇ²/(2|ẅ|) from w(k), w(k−1), w(k−2).

    0 if w already moves the other way, ∞ if it is not decelerating (or history is missing).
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


BRANCHES = ("hold", "natural", "reversal", "infeasible")


@njit(cache=True)
def _branch_kernel(d, z, alpha, c, b1, travel, latched, anticipate, safety, margin, slope_min,
                   du_recover):
    """Numeric core of :func:`duhem_branch_step`; branch as an index into ``BRANCHES``."""
    if d == 0.0 or not math.isfinite(d):
        return 0.0, 0, latched, b1
    s = 1.0 if d > 0.0 else -1.0
    slope_nat = alpha * s * z + b1      # Δv/Δu for a move in direction s
    slope_rev = b1 - alpha * s * z      # Δv/Δu for a move in direction −s
    nat_ok = slope_nat >= slope_min
    rev_ok = slope_rev <= -slope_min
    if nat_ok and rev_ok:
        take_rev = latched
        if not take_rev and anticipate:
            take_rev = travel <= (1.0 + safety) * reversal_rise(s * z, alpha, c, b1) + margin
        if take_rev:
            return d / slope_rev, 2, True, slope_rev
        return d / slope_nat, 1, False, slope_nat
    if nat_ok:
        return d / slope_nat, 1, False, slope_nat
    if rev_ok:
        return d / slope_rev, 2, latched, slope_rev
    # no solution: move u towards w until s·z is back inside the feasible region
    target = (b1 - 2.0 * slope_min) / alpha if alpha > 0.0 else 0.0
    gain = c + alpha * abs(z) - b1
    mag = (abs(z) - target) / gain if gain > 0.0 else du_recover
    mag = min(du_recover, max(mag, slope_min))
    return s * mag, 3, False, slope_nat


def duhem_branch_step(d: float, z: float, alpha: float, c: float, b1: float, travel: float,
                      latched: bool, *, anticipate: bool = True, safety: float = 0.3,
                      margin: float = 1e-4, slope_min: float = 1e-3,
                      du_recover: float = 0.01) -> tuple[float, str, bool, float]:
    """Solve one step of (4.2) for Δu: v(k−1) + α|Δu| z + B1 Δu = v(k−1) + d.

    Returns (Δu, branch, latched, slope) with branch in {"hold", "natural", "reversal",
    "infeasible"} and slope = Δv/Δu of the chosen move (the one-sided sensitivity y_s).
    See :mod:`hysteresis_control.core.inverse` for the case analysis.
    """
    du, code, latched, slope = _branch_kernel(d, z, alpha, c, b1, travel, latched, anticipate,
                                              safety, margin, slope_min, du_recover)
    return du, BRANCHES[code], latched, slope


# ----------------------------------------------------------------------------- slope estimator
@njit(cache=True)
def rls_update(p, P, du, u_prev, v_prev, dv, lam, du_ref, du_min, p_cov):
    """One RLS step (in place) on Δv = p1|Δu|u(k−1) − p2|Δu|v(k−1) + p3Δu; False if skipped."""
    if not abs(du) >= du_min or not math.isfinite(dv):
        return False
    a = abs(du) / du_ref
    phi = np.array([a * u_prev, -a * v_prev, du / du_ref])
    Pphi = P @ phi
    den = lam + phi @ Pphi
    err = dv / du_ref - phi @ p
    k = Pphi / den
    p_new = p + k * err
    if not np.all(np.isfinite(p_new)):
        return False
    p[:] = p_new
    Pn = (P - np.outer(k, Pphi)) / lam
    Pn = 0.5 * (Pn + Pn.T)
    tr = np.trace(Pn)
    if tr > 3.0 * p_cov:     # bound P against wind-up under poor excitation
        Pn *= 3.0 * p_cov / tr
    P[:, :] = Pn
    return True


class SlopeEstimator:
    """RLS estimate of p = (αc, α, B1) in Δv = p1|Δu|u(k−1) − p2|Δu|v(k−1) + p3 Δu (4.2).

    Regressors are divided by ``du_ref`` so P stays well scaled; samples with
    |Δu| < du_min are skipped (no information). Forgetting factor ``lam``.
    """

    def __init__(self, p0=(0.0, 0.0, 1.0), p_cov: float = 1e3, lam: float = 0.9995,
                 du_ref: float = 1e-3, du_min: float = 1e-9) -> None:
        self.p0 = np.array(p0, dtype=float)
        self.p_cov, self.lam = float(p_cov), float(lam)
        self.du_ref, self.du_min = float(du_ref), float(du_min)
        self.reset()

    def reset(self) -> None:
        self.p = self.p0.copy()
        self.P = np.eye(3) * self.p_cov
        self.n = 0

    def update(self, du: float, u_prev: float, v_prev: float, dv: float) -> None:
        if rls_update(self.p, self.P, du, u_prev, v_prev, dv, self.lam, self.du_ref, self.du_min,
                      self.p_cov):
            self.n += 1

    def params(self) -> tuple[float, float, float]:
        """(α̂, ĉ, B̂1); α̂ clipped at 0, ĉ = p1/p2 (0 if α̂ ≈ 0)."""
        p1, p2, p3 = self.p
        alpha = max(0.0, p2)
        c = p1 / p2 if p2 > 1e-6 else 0.0
        return alpha, c, p3

    def slope(self, u: float, v: float, direction: float) -> float:
        p1, p2, p3 = self.p
        return math.copysign(1.0, direction) * (p1 * u - p2 * v) + p3


# ----------------------------------------------------------------------------- DRNNC
@njit(cache=True)
def _normalised_learn(W_I, W_o, X, Q, p, P, v, u, u_prev, v_prev, w0, w1, w2, latched,
                      model_alpha, model_c, model_b1, use_model, anticipate, predict_target, safety,
                      mu, eps, du_max, limit, lam, du_ref, du_min, p_cov):
    """Fused learn() of the normalised rule (one numba call per step, see DRNNCompensator)."""
    rls_update(p, P, u - u_prev, u_prev, v_prev, v - v_prev, lam, du_ref, du_min, p_cov)
    if use_model:
        alpha, c, b1 = model_alpha, model_c, model_b1
    else:
        alpha = max(0.0, p[1])
        c = p[0] / p[1] if p[1] > 1e-6 else 0.0
        b1 = p[2]
    target = w0
    if predict_target and math.isfinite(w1):
        target = 2.0 * w0 - w1                                   # ŵ(k+1)
    d = target - v
    if alpha > 0.0 and c > 0.0:
        sgn = 1.0 if d >= 0.0 else -1.0
        travel = predicted_travel(w0, w1, w2, sgn)
        du, code, latched, slope = _branch_kernel(d, c * u - v, alpha, c, b1, travel, latched,
                                                  anticipate, safety, 1e-4, 1e-3, 0.01)
    else:   # no hysteresis memory identified (yet): a single slope B̂1
        slope = b1 if abs(b1) > 1e-3 else 1.0
        du, code = d / slope, 1
    du = min(du_max, max(-du_max, du))
    go, gi = drnn_grad_norm_sq(W_o, X, Q, True)
    eta = normalised_rate(mu, go + gi, 1.0, eps)                 # (5.10) scaled by μ, y_s folded in δu*
    wmax = drnn_update(W_I, W_o, X, Q, du, eta, eta, True, limit)
    return code, latched, slope, eta, wmax


class DRNNCompensator(Compensator):
    """DRNN hysteresis inverse compensator (fig. 5.3).

    Parameters
    ----------
    n_hidden : int
        Hidden neurons (thesis: 7).
    learning_rule : {"normalised", "thesis"}
        See module docstring.
    init_weight : float
        Uniform initial weight (thesis: 1e-5).
    bias : float
        Bias input.
    theta : float or None
        Θ of (5.31–5.33) (thesis rule). None: the running max of 1, |w|, |v|, |u|.
    omega : float
        Ω of (5.33).
    mu, eps : float
        Normalised rate μ/(ε + y_s²‖∂O/∂W‖²) (normalised rule).
    sensitivity : {"estimated", "model"}
        Slope source for the normalised rule: on-line RLS (:class:`SlopeEstimator`) or the
        given ``model_params`` = (α, c, B1).
    trend_input : bool
        Add the input (w(k) − w(k−1)) / ts_scale (anticipation feature; 4 input nodes).
    weight_limit : float
        Projection bound of every weight.
    du_max : float
        Largest per-step command correction δu*.
    command_limit : float
        |u| is clipped to this.
    diverge_residual, diverge_steps : float, int
        ``diverged`` is raised when |w − v| exceeds diverge_residual × (range of w seen so far)
        for more than diverge_steps consecutive steps (a run-away, not a transient).
    """

    name = "drnn"

    def __init__(self, n_hidden: int = 7, learning_rule: str = "normalised", init_weight: float = 1e-5,
                 bias: float = 1.0, theta: float | None = None, omega: float = 0.9,
                 mu: float = 1.0, eps: float = 1e-9, sensitivity: str = "estimated",
                 model_params: tuple[float, float, float] | None = None, anticipate: bool = True,
                 predict_target: bool = True, trend_input: bool = False, ts_scale: float = 1e-3,
                 weight_limit: float = 100.0, du_max: float = 0.1, command_limit: float = 1e3,
                 diverge_residual: float = 0.5, diverge_steps: int = 200, safety: float = 0.3) -> None:
        if learning_rule not in ("normalised", "thesis"):
            raise ValueError(f"learning_rule must be 'normalised' or 'thesis', got {learning_rule!r}")
        if sensitivity not in ("estimated", "model"):
            raise ValueError(f"sensitivity must be 'estimated' or 'model', got {sensitivity!r}")
        if sensitivity == "model" and model_params is None:
            raise ValueError("sensitivity='model' needs model_params=(alpha, c, b1)")
        if not 0.0 < mu < 2.0:
            raise ValueError(f"mu must be in (0, 2) for ΔV < 0 (5.16), got {mu}")
        self.learning_rule, self.sensitivity = learning_rule, sensitivity
        self.model_params = tuple(float(x) for x in model_params) if model_params else None
        self.bias, self.theta_fixed, self.omega = float(bias), theta, float(omega)
        self.mu, self.eps = float(mu), float(eps)
        self.anticipate, self.predict_target, self.safety = bool(anticipate), bool(predict_target), float(safety)
        self.trend_input, self.ts_scale = bool(trend_input), float(ts_scale)
        self.du_max, self.command_limit = float(du_max), float(command_limit)
        self.diverge_residual, self.diverge_steps = float(diverge_residual), int(diverge_steps)
        n_in = 4 if trend_input else 3
        self.net = DiagonalRecurrentNet(n_in, n_hidden, init_weight, weight_limit=weight_limit)
        self.slopes = SlopeEstimator()
        self.reset()

    # -- interface
    def reset(self) -> None:
        self.net.reset()
        self.slopes.reset()
        self.v_prev = 0.0
        self.u = 0.0
        self.u_applied_prev = 0.0
        self.w = 0.0
        self.w_hist = [math.nan, math.nan, math.nan]
        self.latched = False
        self.branch_code = 0
        self.residual = 0.0
        self.y_s = 1.0
        self.theta_run = 1.0
        self.eta = 0.0
        self.w_min, self.w_max = math.inf, -math.inf
        self.diverged = False
        self.n_nonfinite = 0
        self.n_large = 0
        self._stepped = False

    def step(self, w: float) -> float:
        w = float(w)
        if not math.isfinite(w):
            self.n_nonfinite += 1
            self._stepped = False
            return self.u
        self.w = w
        wh = self.w_hist
        wh[2], wh[1], wh[0] = wh[1], wh[0], w
        if w < self.w_min:
            self.w_min = w
        if w > self.w_max:
            self.w_max = w
        net, inp = self.net, self.net.I
        inp[0], inp[1], inp[2] = w, self.v_prev, self.bias
        if self.trend_input:
            inp[3] = 0.0 if not math.isfinite(wh[1]) else (w - wh[1]) / self.ts_scale
        o = drnn_forward(net.W_I, net.W_o, net.X, net.S, net.Q, inp)
        if not math.isfinite(o):     # cannot happen with bounded weights; never pass it on
            net.reset_state()
            self.n_nonfinite += 1
            self.diverged = True
            self._stepped = False
            return self.u
        net.output = o
        self.u_applied_prev = self.u
        self.u = min(self.command_limit, max(-self.command_limit, o))
        self._stepped = True
        return self.u

    def learn(self, v: float) -> None:
        v = float(v)
        if not math.isfinite(v):
            self.n_nonfinite += 1
            return
        if not self._stepped:
            self.v_prev = v
            return
        self._stepped = False
        e = self.w - v
        self.residual = e
        if self.learning_rule == "thesis":
            self.theta_run = max(self.theta_run, abs(self.w), abs(v), abs(self.u))
            self._learn_thesis(e)
        else:
            self._learn_normalised(v)
        self.v_prev = v
        self._check(e)

    def _learn_thesis(self, e: float) -> None:
        theta = self.theta_fixed if self.theta_fixed is not None else self.theta_run
        n_l, n_h = self.net.n_inputs, self.net.n_hidden
        self.eta = lr_compensator_thesis(n_l, n_h, theta, self.omega)[2]          # (5.33)
        self.y_s = 1.0
        self.net.update(e, self.eta, self.eta)                                    # (5.34a/b)

    def _learn_normalised(self, v: float) -> None:
        n, sl, mp = self.net, self.slopes, self.model_params or (0.0, 0.0, 0.0)
        w0, w1, w2 = self.w_hist
        code, self.latched, self.y_s, self.eta, n.max_abs_weight = _normalised_learn(
            n.W_I, n.W_o, n.X, n.Q, sl.p, sl.P, v, self.u, self.u_applied_prev, self.v_prev,
            w0, w1, w2, self.latched, mp[0], mp[1], mp[2], self.sensitivity == "model",
            self.anticipate, self.predict_target, self.safety, self.mu, self.eps, self.du_max,
            n.weight_limit, sl.lam, sl.du_ref, sl.du_min, sl.p_cov)
        self.branch_code = code

    def _check(self, e: float) -> None:
        lim = self.net.weight_limit
        span = max(self.w_max - self.w_min, 1e-6)
        if abs(e) > self.diverge_residual * span and span > 1e-3:
            self.n_large += 1
        else:
            self.n_large = 0
        if self.n_large > self.diverge_steps or (
                math.isfinite(lim) and self.net.max_abs_weight >= lim):
            self.diverged = True

    def diagnostics(self) -> dict:
        alpha, c, b1 = self.slopes.params()
        return {"residual": self.residual, "u": self.u, "diverged": self.diverged,
                "weight_norm": self.net.weight_norm(), "eta": self.eta, "y_s": self.y_s,
                "branch": BRANCHES[self.branch_code], "nonfinite_inputs": self.n_nonfinite,
                "alpha_hat": alpha, "c_hat": c, "b1_hat": b1}

    def state_dict(self) -> dict:
        """Weights, recurrent state and slope estimate as float64 arrays."""
        d = {k: np.asarray(x) for k, x in self.net.state_dict().items()}
        d.update(slope_p=self.slopes.p.copy(), slope_P=self.slopes.P.copy(),
                 v_prev=np.array(self.v_prev), u=np.array(self.u))
        return d

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; ValueError on a wrong network size or non-finite values."""
        self.net.load_state_dict(state)
        p = np.array(state.get("slope_p", self.slopes.p), dtype=float)
        P = np.array(state.get("slope_P", self.slopes.P), dtype=float)
        if p.shape != (3,) or P.shape != (3, 3) or not (np.all(np.isfinite(p)) and np.all(np.isfinite(P))):
            raise ValueError(f"slope estimator state needs finite slope_p (3,) and slope_P (3, 3), "
                             f"got {p.shape} and {P.shape}")
        vals = {k: float(state.get(k, getattr(self, k))) for k in ("v_prev", "u")}
        if not all(math.isfinite(x) for x in vals.values()):
            raise ValueError(f"non-finite v_prev/u in state: {vals}")
        self.slopes.p, self.slopes.P = p, P
        self.v_prev, self.u = vals["v_prev"], vals["u"]
