r"""The DRNN compensator of chapter 5 (DRNNC, fig. 5.3) with two learning rules.

The network: inputs I(k) = [w(k), v(k−1), bias], 3×7×1 by default
(:class:`~hysteresis_control.core.drnn.DiagonalRecurrentNet`), command u(k) = O(k).

``learning_rule="thesis"``
    (5.34) with the fixed rate (5.33): W^o += η̄ e X, W^I += η̄ e W^o Q, e(k) = w(k) − v(k),
    learnt after v(k) is measured. It drops the sensitivity y_s of (5.9) (assumes y_s = +1)
    — see docs/design.md ("Where the package departs from the thesis") for why it fails at
    the turning points and for A >= 3.

``learning_rule="duhem_rls"`` (this class's default)
    A **Duhem-parametric RLS inverse, with the network trained to output it**; not the
    thesis's model-free DRNN. The command change δu* that brings v onto the target is
    computed from the Duhem model (4.2) with (α, c, B1) identified on line by recursive
    least squares (:class:`~hysteresis_control.core.duhem_rls.DuhemParameterRLS`;
    ``sensitivity="model"`` plugs in known values instead), and the network is then moved
    in one step to output u(k−1) + δu*. The network carries no knowledge of the hysteresis
    that the model does not: 1 hidden neuron gives the same result as 7. Step k:

    1. **Estimate.** The last measured move (Δu, Δv) is one RLS sample of (α, c, B1).
    2. **Solve (4.2) for δu*** (:func:`~hysteresis_control.core.duhem.solve_step`) with
       d = w(k) − v(k−1), z = c u(k−1) − v(k−1): the natural branch, the *reversal* branch
       (u turns back early while w still rises, so z reaches B1/α just as w peaks), or a
       bounded recovery move when v cannot move towards w. The turning point is predicted
       from the trend of w (:func:`~hysteresis_control.core.compensator.predicted_travel`).
       y_s is the one-sided slope of the chosen move.
    3. **Train the network onto it** by (5.9) with the normalised rate
       η_k = μ / (ε + ‖∂O/∂W‖²) (:func:`~hysteresis_control.core.drnn.normalised_rate`;
       y_s is folded into δu* = d / y_s): (5.10)'s bound times μ/2, so 0 < μ < 2 keeps
       ΔV < 0 and μ = 1 moves O(k) onto u(k−1) + δu* to first order. u(k) is the output of
       the updated network from the same recurrent state.

    It adapts at step time, on the current target w(k), which is known when u(k) is asked
    for. (Adapting in learn(k−1) towards a prediction ŵ(k) = 2w(k−1) − w(k−2) instead put a
    z⁻¹(2 − z⁻¹) lag into the w → v path, gain 3 and a sign flip at the Nyquist frequency:
    the fast n = 3 GNNC loop of example 7.3 then oscillated and the compensation error ran
    away to 4e10.)

Boundedness (both rules): every weight is projected onto [−weight_limit, weight_limit]
after each update, |δu*| <= du_max per step, and u is clipped to ``command_limit``.
``diverged`` is raised when a weight sits on the projection bound, u on the command limit,
the residual stays above ``diverge_residual`` × the range of v seen so far for
``diverge_steps`` steps, or the network's output went non-finite; it is sticky until
reset().

The per-step arithmetic of the ``duhem_rls`` rule runs as numba kernels on two named
records, :data:`PARAMETERS` and :data:`STATE`; with numba disabled
(``NUMBA_DISABLE_JIT=1``) the same source runs as plain Python, the reference the fast path
is tested against.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .compensator import Compensator, predicted_travel
from .drnn import (
    DiagonalRecurrentNet,
    drnn_forward,
    drnn_grad_norm_sq,
    drnn_update,
    lr_compensator_thesis,
    normalised_rate,
)
from .duhem import BRANCHES, NATURAL, solve_step
from .duhem_rls import DuhemParameterRLS, duhem_parameters, rls_update
from .records import check_range, field, field_views

__all__ = ["DRNNCompensator", "LEARNING_RULES", "PARAMETERS", "STATE", "MEMORY"]

LEARNING_RULES = ("duhem_rls", "thesis")

#: The tunables the kernels read, by name.
PARAMETERS = np.dtype([
    ("model_alpha", "f8"), ("model_c", "f8"), ("model_b1", "f8"),   # sensitivity="model"
    ("use_model", "b1"),
    ("anticipate", "b1"), ("safety", "f8"),     # turning-point rule of duhem.solve_step
    ("mu", "f8"), ("eps", "f8"),                # normalised rate μ/(ε + ‖∂O/∂W‖²)
    ("du_max", "f8"), ("weight_limit", "f8"), ("command_limit", "f8"), ("bias", "f8"),
    # the RLS estimator's constants, copied from it once (none of them is live)
    ("rls_lambda", "f8"), ("rls_du_ref", "f8"), ("rls_du_min", "f8"), ("rls_p_cov", "f8"),
    ("diverge_residual", "f8"), ("diverge_steps", "i8"),
])

#: The step memory and the run-away test's statistics.
STATE = np.dtype([
    ("u_prev", "f8"),       # u(k−1): the last command, or the applied one learn() was told
    ("u_prev2", "f8"),      # u(k−2)
    ("v_prev", "f8"),       # v(k−1)
    ("v_prev2", "f8"),      # v(k−2)
    ("w", "f8"), ("w1", "f8"), ("w2", "f8"),   # w(k), w(k−1), w(k−2): the turning-point trend
    ("fresh", "b1"),        # (u(k−1) − u(k−2), v(k−1) − v(k−2)) is a move not yet learnt
    ("latched", "b1"),      # on the reversal branch
    ("branch", "i8"),       # duhem.BRANCHES code of the last move
    ("y_s", "f8"),          # its one-sided slope
    ("eta", "f8"),          # the last learning rate
    ("weight_max", "f8"),   # max |weight| after the last update
    # the run-away test of this run: reset() clears it, a checkpoint does not carry it
    ("target", "f8"),       # w(k) of the step whose v is awaited
    ("w_min", "f8"), ("w_max", "f8"), ("v_min", "f8"), ("v_max", "f8"),
    ("n_large", "i8"),      # consecutive steps with a large residual
    ("peak_weight", "f8"),  # max |weight| before or after the last update
    ("u_applied", "f8"),    # the last applied command learn() was told
    ("stepped", "b1"),      # a command of ours will produce the next v
    ("residual", "f8"),     # e(k) = w(k) − v(k)
])

MEMORY = STATE.names[:STATE.names.index("target")]
"""The fields of :data:`STATE` that a checkpoint keeps, in the order of its ``memory``."""

RUNAWAY_RESIDUAL, RUNAWAY_WEIGHT, RUNAWAY_COMMAND = 1, 2, 3


@njit(cache=True)
def take_w(state, w):
    """Start step k on the target w(k): the run-away test's range of w, and the mark that a
    command of ours will produce the next v."""
    st = state[0]
    st["target"] = w
    if w < st["w_min"]:
        st["w_min"] = w
    if w > st["w_max"]:
        st["w_max"] = w
    st["stepped"] = True


@njit(cache=True)
def take_v(state, v, u, has_u):
    """Store the measured v(k) (and the applied u(k) if ``has_u``); True if step(k) made the
    command that produced it, i.e. e(k) = w(k) − v(k) is a learning sample (then in state)."""
    st = state[0]
    st["v_prev2"], st["v_prev"] = st["v_prev"], v
    stepped = st["stepped"]
    if has_u:
        st["u_prev2"], st["u_prev"] = st["u_applied"], u
        st["u_applied"] = u
    elif not stepped:    # no command of ours produced this v: not a move to learn from
        st["v_prev2"], st["fresh"] = v, False
        return False
    st["fresh"] = True
    if not stepped:
        return False
    st["stepped"] = False
    st["residual"] = st["target"] - v
    return True


@njit(cache=True)
def runaway_code(state, parameters, v, weight_max):
    """The run-away test (:meth:`DRNNCompensator._runaway_reason`) on e(k) = residual: the
    code of the first sign that holds (RUNAWAY_*), or 0."""
    st, par = state[0], parameters[0]
    if v < st["v_min"]:
        st["v_min"] = v
    if v > st["v_max"]:
        st["v_max"] = v
    span_w = st["w_max"] - st["w_min"]
    scale = max(min(span_w, st["v_max"] - st["v_min"]), 1e-3)
    if span_w > 1e-3 and abs(st["residual"]) > par["diverge_residual"] * scale:
        st["n_large"] += 1
    else:
        st["n_large"] = 0
    if st["n_large"] > par["diverge_steps"]:
        return RUNAWAY_RESIDUAL
    if max(st["peak_weight"], weight_max) >= par["weight_limit"]:
        return RUNAWAY_WEIGHT
    if abs(st["u_prev"]) >= par["command_limit"]:
        return RUNAWAY_COMMAND
    return 0


@njit(cache=True)
def duhem_rls_learn(state, parameters, v, u, has_u):
    """learn(v(k)) of the ``duhem_rls`` rule (its adaptation is in the step): the run-away
    code."""
    if not take_v(state, v, u, has_u):
        return 0
    return runaway_code(state, parameters, v, state[0]["weight_max"])


@njit(cache=True)
def duhem_rls_step(W_I, W_o, X, S, Q, p, P, parameters, state, w):
    """u(k) of the ``duhem_rls`` rule for w(k), adapting the net (module docstring, 1–3).

    Returns (O(k), u(k), max |weight|): O is the network's output, u = O clipped to the
    command limit.
    """
    take_w(state, w)
    st, par = state[0], parameters[0]
    u1, u2, v1, v2 = st["u_prev"], st["u_prev2"], st["v_prev"], st["v_prev2"]
    if st["fresh"]:
        rls_update(p, P, u1 - u2, u2, v2, v1 - v2, par["rls_lambda"], par["rls_du_ref"],
                   par["rls_du_min"], par["rls_p_cov"])
    if par["use_model"]:
        alpha, c, b1 = par["model_alpha"], par["model_c"], par["model_b1"]
    else:
        alpha, c, b1 = duhem_parameters(p)
    st["w2"], st["w1"], st["w"] = st["w1"], st["w"], w
    d = w - v1
    latched = st["latched"]
    if alpha > 0.0 and c > 0.0:
        direction = 1.0 if d >= 0.0 else -1.0
        travel = predicted_travel(w, st["w1"], st["w2"], direction)
        du, branch, latched, y_s = solve_step(d, c * u1 - v1, alpha, c, b1, travel, latched,
                                              par["anticipate"], par["safety"], 1e-4, 1e-3,
                                              0.01)
    else:   # no hysteresis memory identified (yet): a single slope B̂1
        y_s = b1 if abs(b1) > 1e-3 else 1.0
        du, branch = d / y_s, NATURAL
    du = min(par["du_max"], max(-par["du_max"], du))
    # (5.9) with the normalised rate towards u(k−1) + δu*, then the output of the updated
    # net from the same recurrent state: that is u(k).
    X0 = X.copy()
    Q0 = Q.copy()
    inputs = np.array((w, v1, par["bias"]))
    o = drnn_forward(W_I, W_o, X, S, Q, inputs)
    go, gi = drnn_grad_norm_sq(W_o, X, Q, True)
    eta = normalised_rate(par["mu"], go + gi, 1.0, par["eps"])   # y_s is folded into δu*
    before = st["weight_max"]     # a weight on the bound counts even if this step leaves it
    st["weight_max"] = drnn_update(W_I, W_o, X, Q, u1 + du - o, eta, eta, True,
                                   par["weight_limit"])
    st["peak_weight"] = max(before, st["weight_max"])
    X[:] = X0
    Q[:] = Q0
    o = drnn_forward(W_I, W_o, X, S, Q, inputs)
    u = min(par["command_limit"], max(-par["command_limit"], o))
    st["u_prev2"], st["u_prev"], st["fresh"] = u1, u, False
    st["latched"] = latched
    st["branch"], st["y_s"], st["eta"] = branch, y_s, eta
    return o, u, st["weight_max"]


class DRNNCompensator(Compensator):
    """DRNN hysteresis inverse compensator (fig. 5.3); rules in the module docstring.

    Parameters
    ----------
    n_hidden : int
        Hidden neurons, >= 1 (thesis: 7).
    learning_rule : {"duhem_rls", "thesis"}
        ``"normalised"`` is accepted as the former name of ``"duhem_rls"``.
    init_weight : float
        Uniform initial weight (thesis: 1e-5).
    bias : float
        Bias input.
    theta : float or None
        Θ of (5.31–5.33) (thesis rule). None: the running max of 1, |w|, |v|, |u|.
    omega : float
        Ω of (5.33), in (0, 1).
    mu, eps : float
        Normalised rate μ/(ε + ‖∂O/∂W‖²) (duhem_rls rule), 0 < μ < 2 (5.16), ε > 0.
    sensitivity : {"estimated", "model"}
        Duhem parameters of the duhem_rls rule: identified on line by RLS, or the given
        ``model_params`` = (α, c, B1).
    anticipate, safety : bool, float
        Reverse u early before a turning point of w, when the predicted remaining rise of w
        is <= (1 + safety)·R(ζ) (:func:`~hysteresis_control.core.duhem.reversal_rise`);
        safety >= 0.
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

    def __init__(self, n_hidden: int = 7, learning_rule: str = "duhem_rls",
                 init_weight: float = 1e-5, bias: float = 1.0, theta: float | None = None,
                 omega: float = 0.9, mu: float = 1.0, eps: float = 1e-9,
                 sensitivity: str = "estimated",
                 model_params: tuple[float, float, float] | None = None,
                 anticipate: bool = True, weight_limit: float = 100.0, du_max: float = 0.1,
                 command_limit: float = 1e3, diverge_residual: float = 0.5,
                 diverge_steps: int = 200, safety: float = 0.3) -> None:
        if learning_rule == "normalised":
            learning_rule = "duhem_rls"
        if learning_rule not in LEARNING_RULES:
            raise ValueError(f"learning_rule must be one of {LEARNING_RULES}, "
                             f"got {learning_rule!r}")
        if sensitivity not in ("estimated", "model"):
            raise ValueError(f"sensitivity must be 'estimated' or 'model', got {sensitivity!r}")
        if sensitivity == "model" and model_params is None:
            raise ValueError("sensitivity='model' needs model_params=(alpha, c, b1)")
        for pname, value in (("weight_limit", weight_limit), ("eps", eps)):
            check_range(pname, value, 0.0, low_open=True)
        self.learning_rule, self.sensitivity = learning_rule, sensitivity
        self.model_params = tuple(float(x) for x in model_params) if model_params else None
        self.theta_fixed, self.omega = theta, float(omega)
        self.net = DiagonalRecurrentNet(3, n_hidden, init_weight, weight_limit=weight_limit)
        self.estimator = rls = DuhemParameterRLS()
        self._par = np.zeros(1, dtype=PARAMETERS)
        self._fields = field_views(self._par)
        par = self._par[0]
        if self.model_params:
            par["model_alpha"], par["model_c"], par["model_b1"] = self.model_params
        par["use_model"] = sensitivity == "model"
        par["eps"], par["weight_limit"] = eps, weight_limit
        par["rls_lambda"], par["rls_du_ref"] = rls.lam, rls.du_ref
        par["rls_du_min"], par["rls_p_cov"] = rls.du_min, rls.p_cov
        self.mu, self.safety, self.anticipate, self.bias = mu, safety, anticipate, bias
        self.du_max, self.command_limit = du_max, command_limit
        self.diverge_residual, self.diverge_steps = diverge_residual, diverge_steps
        self._st = np.zeros(1, dtype=STATE)
        self.reset()

    # live tunables (``drnn.mu`` etc. may change while the loop runs), kept in the kernels'
    # PARAMETERS record and checked as they are set
    mu = field("μ of the normalised rate", low=0.0, high=2.0, low_open=True, high_open=True,
               note=" required for ΔV < 0 (5.16)")
    safety = field("anticipation margin", low=0.0)
    anticipate = field("reverse early before a turning point of w", kind=bool)
    du_max = field("largest per-step command correction", low=0.0, low_open=True)
    command_limit = field("|u| is clipped to this", low=0.0, low_open=True)
    diverge_residual = field("run-away test: residual fraction of the range", low=0.0,
                             low_open=True)
    diverge_steps = field("run-away test: consecutive steps above it", low=1, kind=int)
    bias = field("bias input")

    @property
    def u(self) -> float:
        """u(k) of the last step."""
        return float(self._st[0]["u_prev"])

    @property
    def v_prev(self) -> float:
        """The last learned actuator output v(k)."""
        return float(self._st[0]["v_prev"])

    @property
    def residual(self) -> float:
        """e(k) = w(k) − v(k) of the last learned step."""
        return float(self._st[0]["residual"])

    def reset(self) -> None:
        self.net.reset()
        self.estimator.reset()
        self._st[:] = 0
        st = self._st[0]
        st["w"] = st["w1"] = st["w2"] = math.nan   # no history of w: no turning point yet
        st["y_s"] = 1.0
        st["weight_max"] = self.net.max_abs_weight
        st["w_min"] = st["v_min"] = math.inf
        st["w_max"] = st["v_max"] = -math.inf
        self.theta_run = 1.0
        self.diverged = False
        self.diverge_reason = ""
        self.n_nonfinite = 0

    def step(self, w: float) -> float:
        """u(k) for w(k) (duhem_rls rule: the net is adapted first, see the module docstring)."""
        w = float(w)
        state = self._st
        if not math.isfinite(w):
            self.n_nonfinite += 1
            state[0]["stepped"] = False
            return self.u
        net = self.net
        if self.learning_rule == "thesis":
            take_w(state, w)
            st = state[0]
            inputs = net.I
            inputs[0], inputs[1], inputs[2] = w, st["v_prev"], self.bias
            o = drnn_forward(net.W_I, net.W_o, net.X, net.S, net.Q, inputs)
            u = min(self.command_limit, max(-self.command_limit, o))
            st["u_prev2"], st["u_prev"] = st["u_prev"], u
        else:
            rls = self.estimator
            o, u, net.max_abs_weight = duhem_rls_step(net.W_I, net.W_o, net.X, net.S, net.Q,
                                                      rls.p, rls.P, self._par, state, w)
        if not math.isfinite(o):     # cannot happen with bounded weights; never pass it on
            net.reset_state()
            st = state[0]
            st["weight_max"] = net.max_abs_weight
            self.n_nonfinite += 1
            self._diverge(f"non-finite net output {o!r}")
            st["stepped"] = False
            st["u_prev"] = st["u_prev2"]
            return self.u
        net.output = o
        return u

    def learn(self, v: float, u: float | None = None, adapt: bool = True) -> None:
        """Take v(k): residual e(k) = w(k) − v(k), thesis update (5.34), run-away check.

        ``adapt=False``: v and u become the step memory, no weight or estimate moves.

        With ``u`` (the command the actuator applied, which produced v) the step memory
        becomes (u(k−1), u(k)) = (the previously applied command, u): the RLS sample and
        the next step's δu* start from what the actuator really did, however many steps or
        actuator samples came in between.
        """
        v = float(v)
        if not math.isfinite(v):
            self.n_nonfinite += 1
            return
        has_u = u is not None and math.isfinite(u)
        u = float(u) if has_u else 0.0
        state = self._st
        if not adapt:
            take_v(state, v, u, has_u)
            state[0]["fresh"] = False   # no RLS sample for the next step
            return
        if self.learning_rule != "thesis":
            code = duhem_rls_learn(state, self._par, v, u, has_u)
        elif take_v(state, v, u, has_u):
            st = state[0]
            w = float(st["target"])
            self.theta_run = max(self.theta_run, abs(w), abs(v), abs(float(st["u_prev"])))
            theta = self.theta_fixed if self.theta_fixed is not None else self.theta_run
            eta = lr_compensator_thesis(self.net.n_inputs, self.net.n_hidden, theta,
                                        self.omega)[2]                          # (5.33)
            st["eta"] = eta
            self.net.update(w - v, eta, eta)                                    # (5.34a/b)
            code = runaway_code(state, self._par, v, self.net.max_abs_weight)
        else:
            code = 0
        if code:
            self._diverge(self._runaway_reason(code))

    def _runaway_reason(self, code: int) -> str:
        """The run-away test (:func:`runaway_code`) and why it raised ``diverged``.

        Three signs: |e| above ``diverge_residual`` × min(range of w, range of the achieved
        v) for more than ``diverge_steps`` consecutive steps (counted once w has moved by
        1e-3); a weight on its projection bound; or u on ``command_limit``. The smaller range
        is the scale: a controller that winds up behind a compensator that has lost the
        actuator inflates the range of w with the very error it should reveal (example 7.3
        before the fix: |w − v| of 4e10 stayed below half the range of w), and a stuck
        actuator has no range of v at all.
        """
        st = self._st[0]
        if code == RUNAWAY_RESIDUAL:
            scale = max(min(st["w_max"] - st["w_min"], st["v_max"] - st["v_min"]), 1e-3)
            return (f"|w − v| = {abs(st['residual']):.3g} above {self.diverge_residual:g} × "
                    f"{scale:.3g} for {int(st['n_large'])} steps")
        if code == RUNAWAY_WEIGHT:
            return f"a weight reached its bound {self.net.weight_limit:g}"
        return f"u = {st['u_prev']:.3g} on the command limit {self.command_limit:g}"

    def _diverge(self, reason: str) -> None:
        self.diverged = True
        self.diverge_reason = reason

    def diagnostics(self) -> dict:
        alpha, c, b1 = self.estimator.params()
        st = self._st[0]
        return {"residual": self.residual, "u": self.u, "diverged": self.diverged,
                "weight_norm": self.net.max_abs_weight, "eta": float(st["eta"]),
                "y_s": float(st["y_s"]), "branch": BRANCHES[int(st["branch"])],
                "nonfinite_inputs": self.n_nonfinite,
                "alpha_hat": alpha, "c_hat": c, "b1_hat": b1}

    def state_dict(self) -> dict:
        """Weights, recurrent state, RLS estimate and the step memory as float64 arrays."""
        d = {k: np.asarray(x) for k, x in self.net.state_dict().items()}
        st = self._st[0]
        d.update(slope_p=self.estimator.p.copy(), slope_P=self.estimator.P.copy(),
                 memory=np.array([st[f] for f in MEMORY], dtype=float))
        return d

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; ValueError on a wrong network size or non-finite values."""
        self.net.load_state_dict(state)
        p = np.array(state.get("slope_p", self.estimator.p), dtype=float)
        P = np.array(state.get("slope_P", self.estimator.P), dtype=float)
        if (p.shape != (3,) or P.shape != (3, 3)
                or not (np.all(np.isfinite(p)) and np.all(np.isfinite(P)))):
            raise ValueError(f"RLS state needs finite slope_p (3,) and slope_P (3, 3), "
                             f"got {p.shape} and {P.shape}")
        st = self._st[0]
        old = np.array([st[f] for f in MEMORY], dtype=float)
        memory = np.array(state.get("memory", old), dtype=float)
        if memory.shape != (len(MEMORY),) or not np.all(np.isfinite(memory[:4])):
            raise ValueError(f"memory must be a ({len(MEMORY)},) array with finite u and v, "
                             f"got shape {memory.shape}")
        self.estimator.p, self.estimator.P = p, P
        self.net.max_abs_weight = self.net.weight_norm()
        for name, value in zip(MEMORY, memory.tolist()):
            st[name] = value
        st["weight_max"] = self.net.max_abs_weight
        st["u_applied"] = st["u_prev"]
