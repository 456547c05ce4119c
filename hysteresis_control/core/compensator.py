r"""Hysteresis inverse compensators: the interface, and the DRNN compensator of chapter 5.

Compensator interface
---------------------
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

plus ``reset()``, ``diagnostics() -> dict`` (always has ``residual`` = w(k) − v(k), ``u`` and
``diverged``), ``state_dict() -> dict`` (JSON-able) and ``load_state_dict(d)`` (raises
ValueError on a wrong size or non-finite values). A non-finite w holds the last valid u; a
non-finite v is not learned from. No method ever returns NaN.

DRNNCompensator (DRNNC, fig. 5.3)
---------------------------------
Inputs I(k) = [w(k), v(k−1), bias], 3×7×1 by default,
u(k) = O(k). Two learning rules:

``learning_rule="thesis"`` — (5.34) with the fixed rate (5.33): W^o += η̄ e X,
W^I += η̄ e W^o Q, e = w − v. It drops the sensitivity y_s of (5.9) (assumes y_s = +1) — see
docs/design.md ("Where the package departs from the thesis") for why it fails at the
turning points and for A >= 3.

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
3. **Adapt at step time, on the current target.** w(k) is known when u(k) is asked for,
   so step(k) adapts the net towards u(k−1) + δu* with δu* solving (4.2) for
   d = w(k) − v(k−1), and returns the updated net's output. (Adapting in learn(k−1)
   towards a prediction ŵ(k) = 2w(k−1) − w(k−2) instead put a z⁻¹(2 − z⁻¹) lag into the
   w → v path, gain 3 and a sign flip at the Nyquist frequency: the fast n = 3 GNNC loop of
   example 7.3 then oscillated and the compensation error ran away to 4e10.)

Boundedness: every weight is projected onto [−weight_limit, weight_limit] after each update,
|δu*| <= du_max per step, and u is clipped to ``command_limit``. ``diagnostics()['diverged']``
is raised when a weight sits on the projection bound, u on the command limit, the residual
stays above ``diverge_residual`` × the range of v seen so far for ``diverge_steps`` steps, or
the net output went non-finite; the flag is sticky until reset().
"""

from __future__ import annotations

import abc
import math

import numpy as np
from numba import njit

from .drnn import (DiagonalRecurrentNet, drnn_forward, drnn_grad_norm_sq, drnn_update,
                   lr_compensator_thesis, normalised_rate)

__all__ = ["Compensator", "DRNNCompensator", "compensate", "duhem_branch_step", "reversal_rise",
           "predicted_travel", "SlopeEstimator"]


class Compensator(abc.ABC):
    """Hysteresis inverse compensator: w(k) -> u(k), learning from the measured v(k)."""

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
    r"""One RLS step (in place) on Δv = p1|Δu|u(k−1) − p2|Δu|v(k−1) + p3Δu; False if skipped.

    With the regressor φ = (|Δu|u(k−1), −|Δu|v(k−1), Δu)/du_ref:

    .. math::

        k = \frac{Pφ}{λ + φ^T Pφ},\quad p \leftarrow p + k\,(Δv/du_{ref} − φ^T p),\quad
        P \leftarrow \mathrm{sym}\bigl((P − k\,(Pφ)^T)/λ\bigr)

    and P scaled down to trace 3·p_cov when it grows beyond (wind-up under poor excitation).
    Written out for the three parameters: numpy's 3-vector algebra (a dozen temporaries and
    three BLAS calls) cost more than the rest of the compensator's step.
    """
    if not abs(du) >= du_min or not math.isfinite(dv):
        return False
    a = abs(du) / du_ref
    f0, f1, f2 = a * u_prev, -a * v_prev, du / du_ref
    g0 = P[0, 0] * f0 + P[0, 1] * f1 + P[0, 2] * f2      # g = Pφ
    g1 = P[1, 0] * f0 + P[1, 1] * f1 + P[1, 2] * f2
    g2 = P[2, 0] * f0 + P[2, 1] * f1 + P[2, 2] * f2
    den = lam + (f0 * g0 + f1 * g1 + f2 * g2)
    err = dv / du_ref - (f0 * p[0] + f1 * p[1] + f2 * p[2])
    k0, k1, k2 = g0 / den, g1 / den, g2 / den
    p0, p1, p2 = p[0] + k0 * err, p[1] + k1 * err, p[2] + k2 * err
    if not (math.isfinite(p0) and math.isfinite(p1) and math.isfinite(p2)):
        return False
    p[0], p[1], p[2] = p0, p1, p2
    k, g = (k0, k1, k2), (g0, g1, g2)
    for i in range(3):
        for j in range(i, 3):
            P[i, j] = P[j, i] = 0.5 * ((P[i, j] - k[i] * g[j]) / lam + (P[j, i] - k[j] * g[i]) / lam)
    tr = P[0, 0] + P[1, 1] + P[2, 2]
    if tr > 3.0 * p_cov:
        scale = 3.0 * p_cov / tr
        for i in range(3):
            for j in range(3):
                P[i, j] *= scale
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
        p1, p2, p3 = self.p.tolist()
        alpha = max(0.0, p2)
        c = p1 / p2 if p2 > 1e-6 else 0.0
        return alpha, c, p3

    def slope(self, u: float, v: float, direction: float) -> float:
        p1, p2, p3 = self.p
        return math.copysign(1.0, direction) * (p1 * u - p2 * v) + p3


# ----------------------------------------------------------------------------- DRNNC
# Layout of the DRNNC's parameter vector ``par`` and state vector ``st`` (one numba call per step).
(_P_MODEL_A, _P_MODEL_C, _P_MODEL_B1, _P_USE_MODEL, _P_ANTICIPATE, _P_SAFETY, _P_MU, _P_EPS,
 _P_DU_MAX, _P_LIMIT, _P_CMD_LIMIT, _P_BIAS, _P_RLS_LAM, _P_RLS_DU_REF, _P_RLS_DU_MIN, _P_RLS_P_COV,
 _P_DIV_RESIDUAL, _P_DIV_STEPS, _P_SIZE) = range(19)
# st[:_S_SIZE] is the step memory a checkpoint keeps; the _R_ slots after it are the run-away
# monitor's statistics of this run, which reset() clears and a checkpoint does not carry.
(_S_U1, _S_U2, _S_V1, _S_V2, _S_W0, _S_W1, _S_W2, _S_FRESH, _S_LATCHED, _S_BRANCH, _S_YS,
 _S_ETA, _S_WMAX, _S_SIZE) = range(14)
(_R_W, _R_W_MIN, _R_W_MAX, _R_V_MIN, _R_V_MAX, _R_N_LARGE, _R_PEAK, _R_U_APPLIED, _R_STEPPED,
 _R_RESIDUAL, _ST_LEN) = range(_S_SIZE, _S_SIZE + 11)
#: Run-away codes of :func:`_monitor` (0: none).
_RUNAWAY_RESIDUAL, _RUNAWAY_WEIGHT, _RUNAWAY_COMMAND = 1, 2, 3


@njit(cache=True)
def _take_w(st, w):
    """Start step k on the target w(k): the run-away test's range of w, and the mark that a
    command of ours will produce the next v."""
    st[_R_W] = w
    if w < st[_R_W_MIN]:
        st[_R_W_MIN] = w
    if w > st[_R_W_MAX]:
        st[_R_W_MAX] = w
    st[_R_STEPPED] = 1.0


@njit(cache=True)
def _take_v(st, v, u, has_u):
    """Store the measured v(k) (and the applied u(k) if ``has_u``); True if step(k) made the
    command that produced it, i.e. e(k) = w(k) − v(k) is a learning sample (then in st)."""
    st[_S_V2], st[_S_V1] = st[_S_V1], v
    stepped = st[_R_STEPPED] != 0.0
    if has_u:
        st[_S_U2], st[_S_U1] = st[_R_U_APPLIED], u
        st[_R_U_APPLIED] = u
    elif not stepped:    # no command of ours produced this v: not a slope sample
        st[_S_V2], st[_S_FRESH] = v, 0.0
        return False
    st[_S_FRESH] = 1.0
    if not stepped:
        return False
    st[_R_STEPPED] = 0.0
    st[_R_RESIDUAL] = st[_R_W] - v
    return True


@njit(cache=True)
def _monitor(st, par, v, weight_max):
    """Run-away test (:meth:`DRNNCompensator._runaway_reason`) on e(k) = st[_R_RESIDUAL]: the code of
    the first sign that holds (_RUNAWAY_*), or 0."""
    if v < st[_R_V_MIN]:
        st[_R_V_MIN] = v
    if v > st[_R_V_MAX]:
        st[_R_V_MAX] = v
    span_w = st[_R_W_MAX] - st[_R_W_MIN]
    scale = max(min(span_w, st[_R_V_MAX] - st[_R_V_MIN]), 1e-3)
    if span_w > 1e-3 and abs(st[_R_RESIDUAL]) > par[_P_DIV_RESIDUAL] * scale:
        st[_R_N_LARGE] += 1.0
    else:
        st[_R_N_LARGE] = 0.0
    if st[_R_N_LARGE] > par[_P_DIV_STEPS]:
        return _RUNAWAY_RESIDUAL
    if max(st[_R_PEAK], weight_max) >= par[_P_LIMIT]:
        return _RUNAWAY_WEIGHT
    if abs(st[_S_U1]) >= par[_P_CMD_LIMIT]:
        return _RUNAWAY_COMMAND
    return 0


@njit(cache=True)
def _normalised_learn(st, par, v, u, has_u):
    """learn(v) of the normalised rule (its adaptation is in the step): the run-away code."""
    if not _take_v(st, v, u, has_u):
        return 0
    return _monitor(st, par, v, st[_S_WMAX])


@njit(cache=True)
def _normalised_step(W_I, W_o, X, S, Q, p, P, par, st, w):
    """u(k) of the normalised rule for the desired output w(k), adapting the net (see the class).

    Uses u(k−1), u(k−2), v(k−1), v(k−2) from ``st``: the slope estimate learns from the
    last measured move, the branch solver gives δu* for the target w(k) itself, and the
    weights move along ∂O/∂W so that O(k) = u(k−1) + δu* to first order.
    """
    _take_w(st, w)
    u1, u2, v1, v2 = st[_S_U1], st[_S_U2], st[_S_V1], st[_S_V2]
    if st[_S_FRESH] != 0.0:
        rls_update(p, P, u1 - u2, u2, v2, v1 - v2, par[_P_RLS_LAM], par[_P_RLS_DU_REF],
                   par[_P_RLS_DU_MIN], par[_P_RLS_P_COV])
    if par[_P_USE_MODEL] != 0.0:
        alpha, c, b1 = par[_P_MODEL_A], par[_P_MODEL_C], par[_P_MODEL_B1]
    else:
        alpha = max(0.0, p[1])
        c = p[0] / p[1] if p[1] > 1e-6 else 0.0
        b1 = p[2]
    st[_S_W2], st[_S_W1], st[_S_W0] = st[_S_W1], st[_S_W0], w
    d = w - v1
    latched = st[_S_LATCHED] != 0.0
    if alpha > 0.0 and c > 0.0:
        sgn = 1.0 if d >= 0.0 else -1.0
        travel = predicted_travel(w, st[_S_W1], st[_S_W2], sgn)
        du, code, latched, slope = _branch_kernel(d, c * u1 - v1, alpha, c, b1, travel, latched,
                                                  par[_P_ANTICIPATE] != 0.0, par[_P_SAFETY],
                                                  1e-4, 1e-3, 0.01)
    else:   # no hysteresis memory identified (yet): a single slope B̂1
        slope = b1 if abs(b1) > 1e-3 else 1.0
        du, code = d / slope, 1
    du_max = par[_P_DU_MAX]
    du = min(du_max, max(-du_max, du))
    # Forward pass with I(k), then the normalised step (5.9)/(5.10) towards u(k−1) + δu*,
    # then the output of the updated net from the same recurrent state: that is u(k).
    X0 = X.copy()
    Q0 = Q.copy()
    inp = np.array((w, v1, par[_P_BIAS]))
    o = drnn_forward(W_I, W_o, X, S, Q, inp)
    go, gi = drnn_grad_norm_sq(W_o, X, Q, True)
    eta = normalised_rate(par[_P_MU], go + gi, 1.0, par[_P_EPS])   # y_s folded into δu*
    before = st[_S_WMAX]     # a weight on the bound counts even if this step leaves it
    st[_S_WMAX] = drnn_update(W_I, W_o, X, Q, u1 + du - o, eta, eta, True, par[_P_LIMIT])
    st[_R_PEAK] = max(before, st[_S_WMAX])
    X[:] = X0
    Q[:] = Q0
    o = drnn_forward(W_I, W_o, X, S, Q, inp)
    lim = par[_P_CMD_LIMIT]
    u = min(lim, max(-lim, o))
    st[_S_U2], st[_S_U1], st[_S_FRESH] = u1, u, 0.0
    st[_S_LATCHED] = 1.0 if latched else 0.0
    st[_S_BRANCH], st[_S_YS], st[_S_ETA] = code, slope, eta
    return o, u


class DRNNCompensator(Compensator):
    """DRNN hysteresis inverse compensator (fig. 5.3).

    Parameters
    ----------
    n_hidden : int
        Hidden neurons, >= 1 (thesis: 7).
    learning_rule : {"normalised", "thesis"}
        See module docstring.
    init_weight : float
        Uniform initial weight (thesis: 1e-5).
    bias : float
        Bias input.
    theta : float or None
        Θ of (5.31–5.33) (thesis rule). None: the running max of 1, |w|, |v|, |u|.
    omega : float
        Ω of (5.33), in (0, 1).
    mu, eps : float
        Normalised rate μ/(ε + y_s²‖∂O/∂W‖²) (normalised rule), 0 < μ < 2 (5.16), ε > 0.
    sensitivity : {"estimated", "model"}
        Slope source for the normalised rule: on-line RLS (:class:`SlopeEstimator`) or the
        given ``model_params`` = (α, c, B1).
    anticipate, safety : bool, float
        Reverse u early before a turning point of w, when the predicted remaining rise of w
        is <= (1 + safety)·R(ζ) (see :func:`duhem_branch_step`); safety >= 0.
    weight_limit : float
        Projection bound of every weight, > 0.
    du_max : float
        Largest per-step command correction δu*, command units, > 0.
    command_limit : float
        |u| is clipped to this, command units, > 0.
    diverge_residual, diverge_steps : float, int
        Run-away test, see :meth:`_runaway_reason`.
    """

    name = "drnn"

    def __init__(self, n_hidden: int = 7, learning_rule: str = "normalised", init_weight: float = 1e-5,
                 bias: float = 1.0, theta: float | None = None, omega: float = 0.9,
                 mu: float = 1.0, eps: float = 1e-9, sensitivity: str = "estimated",
                 model_params: tuple[float, float, float] | None = None, anticipate: bool = True,
                 weight_limit: float = 100.0, du_max: float = 0.1, command_limit: float = 1e3,
                 diverge_residual: float = 0.5, diverge_steps: int = 200, safety: float = 0.3) -> None:
        if learning_rule not in ("normalised", "thesis"):
            raise ValueError(f"learning_rule must be 'normalised' or 'thesis', got {learning_rule!r}")
        if sensitivity not in ("estimated", "model"):
            raise ValueError(f"sensitivity must be 'estimated' or 'model', got {sensitivity!r}")
        if sensitivity == "model" and model_params is None:
            raise ValueError("sensitivity='model' needs model_params=(alpha, c, b1)")
        if not 0.0 < mu < 2.0:
            raise ValueError(f"mu = {mu!r} is outside (0, 2) required for ΔV < 0 (5.16)")
        for pname, value in (("weight_limit", weight_limit), ("du_max", du_max),
                             ("command_limit", command_limit), ("diverge_residual", diverge_residual),
                             ("eps", eps)):
            if not value > 0.0:
                raise ValueError(f"{pname} = {value!r} is outside (0, inf)")
        if int(diverge_steps) != diverge_steps or diverge_steps < 1:
            raise ValueError(f"diverge_steps = {diverge_steps!r} must be an integer >= 1")
        if not safety >= 0.0:
            raise ValueError(f"safety = {safety!r} is outside [0, inf)")
        self.learning_rule, self.sensitivity = learning_rule, sensitivity
        self.model_params = tuple(float(x) for x in model_params) if model_params else None
        self.theta_fixed, self.omega = theta, float(omega)
        self._par = np.zeros(_P_SIZE)
        if self.model_params:
            self._par[_P_MODEL_A:_P_MODEL_B1 + 1] = self.model_params
        self._par[_P_USE_MODEL] = float(sensitivity == "model")
        self._par[_P_BIAS], self._par[_P_EPS] = float(bias), float(eps)
        self._par[_P_LIMIT] = float(weight_limit)
        self.anticipate, self.safety, self.mu = anticipate, safety, mu
        self.du_max, self.command_limit = du_max, command_limit
        self.diverge_residual, self.diverge_steps = diverge_residual, diverge_steps
        self.net = DiagonalRecurrentNet(3, n_hidden, init_weight, weight_limit=weight_limit)
        self.slopes = sl = SlopeEstimator()
        self._par[_P_RLS_LAM:_P_RLS_P_COV + 1] = sl.lam, sl.du_ref, sl.du_min, sl.p_cov
        self._st = np.zeros(_ST_LEN)
        self.reset()

    # -- live parameters (``drnn.mu`` etc. may change while the loop runs): kept in the kernel's vector
    def _live(index: int, kind=float, doc: str = ""):
        def get(self):
            return kind(self._par[index])

        def set_(self, value):
            self._par[index] = float(value)
        return property(get, set_, doc=doc)

    mu = _live(_P_MU, doc="μ of the normalised rate")
    safety = _live(_P_SAFETY, doc="anticipation margin")
    anticipate = _live(_P_ANTICIPATE, bool, "reverse early before a turning point of w")
    du_max = _live(_P_DU_MAX, doc="largest per-step command correction")
    command_limit = _live(_P_CMD_LIMIT, doc="|u| is clipped to this")
    diverge_residual = _live(_P_DIV_RESIDUAL, doc="run-away test: residual fraction of the range")
    diverge_steps = _live(_P_DIV_STEPS, int, "run-away test: consecutive steps above it")
    bias = _live(_P_BIAS, doc="bias input")
    del _live

    @property
    def u(self) -> float:
        """u(k) of the last step."""
        return self._st.item(_S_U1)

    @property
    def v_prev(self) -> float:
        """The last learned actuator output v(k)."""
        return self._st.item(_S_V1)

    # -- interface
    def reset(self) -> None:
        self.net.reset()
        self.slopes.reset()
        st = self._st
        st[:] = 0.0
        st[_S_W0:_S_W2 + 1] = math.nan   # no history of w: no turning-point prediction yet
        st[_S_YS] = 1.0
        st[_S_WMAX] = self.net.max_abs_weight
        st[_R_W_MIN] = st[_R_V_MIN] = math.inf
        st[_R_W_MAX] = st[_R_V_MAX] = -math.inf
        self.theta_run = 1.0
        self.diverged = False
        self.diverge_reason = ""
        self.n_nonfinite = 0

    @property
    def residual(self) -> float:
        """e(k) = w(k) − v(k) of the last learned step."""
        return self._st.item(_R_RESIDUAL)

    def step(self, w: float) -> float:
        """u(k) for w(k) (normalised rule: the net is adapted first, see the module docstring)."""
        w = float(w)
        st = self._st
        if not math.isfinite(w):
            self.n_nonfinite += 1
            st[_R_STEPPED] = 0.0
            return st.item(_S_U1)
        net = self.net
        if self.learning_rule == "thesis":
            _take_w(st, w)
            inp = net.I
            inp[0], inp[1], inp[2] = w, st.item(_S_V1), self.bias
            o = drnn_forward(net.W_I, net.W_o, net.X, net.S, net.Q, inp)
            u = min(self.command_limit, max(-self.command_limit, o))
            st[_S_U2], st[_S_U1] = st[_S_U1], u
        else:
            sl = self.slopes
            o, u = _normalised_step(net.W_I, net.W_o, net.X, net.S, net.Q, sl.p, sl.P, self._par, st, w)
            net.max_abs_weight = st.item(_S_WMAX)
        if not math.isfinite(o):     # cannot happen with bounded weights; never pass it on
            net.reset_state()
            st[_S_WMAX] = net.max_abs_weight
            self.n_nonfinite += 1
            self._diverge(f"non-finite net output {o!r}")
            st[_R_STEPPED] = 0.0
            st[_S_U1] = st[_S_U2]
            return st.item(_S_U1)
        net.output = o
        return u

    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        """Take v(k): residual e(k) = w(k) − v(k), thesis update (5.34), run-away check.

        ``adapt=False``: v and u become the step memory, no weight or slope estimate moves.

        With ``u`` (the command the actuator applied, which produced v) the step memory
        becomes (u(k−1), u(k)) = (the previously applied command, u): the slope estimate
        and the next step's δu* start from what the actuator really did, however many
        steps or actuator samples came in between.
        """
        v = float(v)
        if not math.isfinite(v):
            self.n_nonfinite += 1
            return
        has_u = u is not None and math.isfinite(u)
        u = float(u) if has_u else 0.0
        st = self._st
        if not adapt:
            _take_v(st, v, u, has_u)
            st[_S_FRESH] = 0.0   # no slope sample for the next step's estimator
            return
        if self.learning_rule != "thesis":
            code = _normalised_learn(st, self._par, v, u, has_u)
        elif _take_v(st, v, u, has_u):
            w = st.item(_R_W)
            self.theta_run = max(self.theta_run, abs(w), abs(v), abs(st.item(_S_U1)))
            theta = self.theta_fixed if self.theta_fixed is not None else self.theta_run
            eta = lr_compensator_thesis(self.net.n_inputs, self.net.n_hidden, theta, self.omega)[2]  # (5.33)
            st[_S_ETA] = eta
            self.net.update(w - v, eta, eta)                                                      # (5.34a/b)
            code = _monitor(st, self._par, v, self.net.max_abs_weight)
        else:
            code = 0
        if code:
            self._diverge(self._runaway_reason(code))

    def _runaway_reason(self, code: int) -> str:
        """The run-away test (:func:`_monitor`) and why it raised ``diverged``.

        Three signs: |e| above ``diverge_residual`` × min(range of w, range of the achieved
        v) for more than ``diverge_steps`` consecutive steps (counted once w has moved by
        1e-3); a weight on its projection bound; or u on ``command_limit``. The smaller range
        is the scale: a controller that winds up behind a compensator that has lost the
        actuator inflates the range of w with the very error it should reveal (example 7.3
        before the fix: |w − v| of 4e10 stayed below half the range of w), and a stuck
        actuator has no range of v at all.
        """
        st = self._st
        if code == _RUNAWAY_RESIDUAL:
            scale = max(min(st[_R_W_MAX] - st[_R_W_MIN], st[_R_V_MAX] - st[_R_V_MIN]), 1e-3)
            return (f"|w − v| = {abs(st[_R_RESIDUAL]):.3g} above {self.diverge_residual:g} × "
                    f"{scale:.3g} for {int(st[_R_N_LARGE])} steps")
        if code == _RUNAWAY_WEIGHT:
            return f"a weight reached its bound {self.net.weight_limit:g}"
        return f"u = {st[_S_U1]:.3g} on the command limit {self.command_limit:g}"

    def _diverge(self, reason: str) -> None:
        self.diverged = True
        self.diverge_reason = reason

    def diagnostics(self) -> dict:
        alpha, c, b1 = self.slopes.params()
        branch, y_s, eta = self._st[_S_BRANCH:_S_ETA + 1].tolist()
        return {"residual": self.residual, "u": self._st.item(_S_U1), "diverged": self.diverged,
                "weight_norm": self.net.max_abs_weight, "eta": eta, "y_s": y_s,
                "branch": BRANCHES[int(branch)], "nonfinite_inputs": self.n_nonfinite,
                "alpha_hat": alpha, "c_hat": c, "b1_hat": b1}

    def state_dict(self) -> dict:
        """Weights, recurrent state, slope estimate and the step memory as float64 arrays."""
        d = {k: np.asarray(x) for k, x in self.net.state_dict().items()}
        d.update(slope_p=self.slopes.p.copy(), slope_P=self.slopes.P.copy(),
                 memory=self._st[:_S_SIZE].copy())
        return d

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; ValueError on a wrong network size or non-finite values."""
        self.net.load_state_dict(state)
        p = np.array(state.get("slope_p", self.slopes.p), dtype=float)
        P = np.array(state.get("slope_P", self.slopes.P), dtype=float)
        if p.shape != (3,) or P.shape != (3, 3) or not (np.all(np.isfinite(p)) and np.all(np.isfinite(P))):
            raise ValueError(f"slope estimator state needs finite slope_p (3,) and slope_P (3, 3), "
                             f"got {p.shape} and {P.shape}")
        mem = np.array(state.get("memory", self._st[:_S_SIZE]), dtype=float)
        if mem.shape != (_S_SIZE,) or not np.all(np.isfinite(mem[:_S_W0])):
            raise ValueError(f"memory must be a finite ({_S_SIZE},) array, got shape {mem.shape}")
        self.slopes.p, self.slopes.P = p, P
        self.net.max_abs_weight = self.net.weight_norm()
        self._st[:_S_SIZE] = mem
        self._st[_S_WMAX] = self.net.max_abs_weight
        self._st[_R_U_APPLIED] = mem.item(_S_U1)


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
