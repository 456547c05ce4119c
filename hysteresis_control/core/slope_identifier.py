r"""A DRNN identifier of a hysteresis' one-sided sensitivity y_s = ∂v/∂u, learnt from data.

The update of an inverse (5.2)/(5.9) needs the actuator's sensitivity y_s, and §5.2 takes it
from a DRNN identifier (5.20–5.25). A rate-independent hysteresis has two sensitivities at
every state, one for each direction of motion (for the Duhem model (4.2) they are
α(c u − v) + B1 and B1 − α(c u − v); for backlash 0 and m inside and at the teeth), so one
smooth derivative of a network cannot carry them. This identifier predicts the next output
as

.. math::

    \hat v(k) = v(k-1) + \hat y_s\bigl(\sigma(k)\bigr)\,\Delta u(k), \qquad
    \hat y_s(\sigma) = \hat k + \sum_j W^o_{\sigma j} X_j(k)
        + W^o_{\sigma u}\,\frac{u(k-1)}{\Theta_0} + W^o_{\sigma v}\,\frac{v(k-1)}{\Theta_0}
        + W^o_{\sigma 1},\qquad
    \sigma = \operatorname{sgn}\Delta u(k),

so :math:`\partial \hat v(k)/\partial u(k) = \hat y_s(\sigma)`: (5.25) for this structure.
The hidden layer is the thesis's diagonal recurrent layer (3.14–3.15) with the fixed input
weights of §4.4, fed with the direction σ, the scaled state u(k−1)/Θ, v(k−1)/Θ, a bias, and
the travel of u since its last turning point u_r, r = σ (u(k−1) − u_r)/Θ:

.. math::

    S_j(k) = X_j(k-1) + W^I_{\sigma j}\sigma + W^I_{u j}\,\frac{u(k-1)}{\Theta}
             + W^I_{v j}\,\frac{v(k-1)}{\Theta} + W^I_{b j} b + W^I_{r j} r,
             \qquad X_j(k) = f(S_j(k))  (3.11)

u_r is where the last run of moves in direction σ began; a move against the last one is a
turn now (r = 0). The branch a rate-independent hysteresis follows after a reversal is set by
where it turned (the wiping-out memory of Preisach-type models, the exponential approach of
the Duhem model (4.1) from its reversal point), so r lets the neurons tell the start of a
branch from its middle at the same (u, v): without it a head has one answer for both.

The output layer also sees the inputs directly (u, v at the fixed scale Θ₀ of the first
input scale, and a constant), as a network with direct input–output connections does: a
sensitivity that is affine in the state (the Duhem model's is) is then carried by three
weights rather than approximated by the neurons, and it extrapolates as a plane. The scale
is Θ₀, not Θ, so a direct weight keeps its meaning when Θ grows: with Θ, a step of example
7.1 to twice its range re-scaled the learnt plane under the compensator and its inner loop
wandered for seconds at rest.

There is one output layer per direction ("up", "down"), so what the identifier learns about
one side does not overwrite the other, which it sees only after reversals. With W^I fixed
the prediction is linear in W^o, and each head is fitted by recursive least squares with
forgetting λ — the exact minimiser of the exponentially weighted squared slope error that
the gradient rule (4.30) descends. k̂ is the data's mean slope ΣΔuΔv/ΣΔu² (the chord of
the loop), so an identifier that has seen little predicts the gain-matched slope.

A sample with |Δu| below ``du_min`` carries no slope information and is not learnt from:
nothing moves while the actuator rests (no drift without excitation), and the covariance is
kept below its initial size (no wind-up, Åström & Wittenmark).

*Turning points are weighted.* The first sample after a turn that ends a run of at least
``turn_travel``·Θ counts ``turn_weight`` times in the least squares. It is the only sample
of the reversal slope at r = 0 that a turn gives, against thousands along each branch; when
the compensator fails to anticipate a turn it crosses the reversal's region in a few large
steps, and unweighted those few samples never taught the head the slope it needed to
anticipate the next one (on the Duhem loops the outcome flipped between 0.1 % and 10 % of
the range with the smallest change of the network). The run length keeps a dither's turns
out.

:meth:`OneSidedSlopeIdentifier.uncertainty` is φᵀPφ / (p0 φᵀφ): 1 where the head has seen
nothing like the query, → 0 where it has seen much. The compensator trusts a slope only
where it is small.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .records import kernel_argument, record

__all__ = ["OneSidedSlopeIdentifier", "IDENTIFIER_STATE", "UP", "DOWN"]

UP, DOWN = 0, 1
"""Output heads: the slope of a move up (σ = +1) and down (σ = −1)."""

#: Scalar state of the identifier, one record (numba reads and writes the fields by name).
IDENTIFIER_STATE = np.dtype([
    ("theta", "f8"),             # Θ: input scale, grows to the largest |u|, |v| seen
    ("bias", "f8"),              # b: bias input
    ("forgetting", "f8"),        # λ of the heads' least squares
    ("p0", "f8"),                # initial covariance (and bound of each diagonal entry)
    ("mean_forgetting", "f8"),   # forgetting of k̂'s sums
    ("du_min", "f8"),            # smaller moves are not samples
    ("k_num", "f8"),             # ΣΔuΔv
    ("k_den", "f8"),             # ΣΔu²
    ("samples", "i8"),           # samples learnt from
    ("negative_samples", "i8"),  # of which Δv/Δu < −NEGATIVE_SLOPE: the actuator can move against u
    ("max_slope", "f8"),         # the largest Δv/Δu seen
    ("theta0", "f8"),            # Θ₀: the fixed scale of the direct inputs
    ("sigma_run", "f8"),         # direction of the last move (0: none yet)
    ("u_turn", "f8"),            # u_r: where the run of moves in that direction began
    ("turn_weight", "f8"),       # weight of the first sample after a turn
    ("turn_travel", "f8"),       # the run a turn ends must span this × Θ to be weighted
])

N_DIRECT = 3
"""Direct inputs of the output layer after the neurons: u/Θ₀, v/Θ₀, 1."""

NEGATIVE_SLOPE = 0.02
"""A sample with Δv/Δu below −NEGATIVE_SLOPE counts as a negative sensitivity seen."""


def direction_head(sigma: float) -> int:
    """The output head for a move of sign ``sigma``."""
    return UP if sigma > 0.0 else DOWN


@njit(cache=True)
def turning_point(ident, sigma, u):
    """u_r of a move in direction σ from u: where the current run began, or u for a turn."""
    return ident.u_turn if sigma == ident.sigma_run else u


@njit(cache=True)
def note_move(ident, sigma, u_prev):
    """Advance the run memory over a real move from u_prev; True if it ends a run long enough
    to be a turning point (module docstring)."""
    if sigma == ident.sigma_run:
        return False
    turned = (ident.sigma_run != 0.0
              and abs(u_prev - ident.u_turn) >= ident.turn_travel * ident.theta)
    ident.sigma_run, ident.u_turn = sigma, u_prev
    return turned


@njit(cache=True)
def hidden_layer(W_I, X_prev, sigma, u, v, u_turn, ident, phi):
    """The regressor φ of a move in direction σ from (u, v), u_r = ``u_turn``, into ``phi``:
    X_j = f(X_j(k−1) + W^I_σj σ + W^I_uj u/Θ + W^I_vj v/Θ + W^I_bj b + W^I_rj r) (3.14–3.15)
    for the neurons, then the direct inputs u/Θ₀, v/Θ₀, 1."""
    u_s = u / ident.theta
    v_s = v / ident.theta
    r = sigma * (u - u_turn) / ident.theta
    n = W_I.shape[1]
    for j in range(n):
        s = (X_prev[j] + W_I[0, j] * sigma + W_I[1, j] * u_s + W_I[2, j] * v_s
             + W_I[3, j] * ident.bias + W_I[4, j] * r)
        phi[j] = 0.5 * math.tanh(s) + 1.5
    phi[n] = u / ident.theta0
    phi[n + 1] = v / ident.theta0
    phi[n + 2] = 1.0


@njit(cache=True)
def mean_slope(ident):
    """k̂ = ΣΔuΔv / ΣΔu² (the sums start from a prior k̂ = 1)."""
    return ident.k_num / ident.k_den


@njit(cache=True)
def head_slope(W_o, head, phi, ident):
    """ŷ_s(σ) = k̂ + Σ_j W^o_σj φ_j (the neurons and the direct inputs)."""
    o = 0.0
    for j in range(phi.shape[0]):
        o += W_o[head, j] * phi[j]
    return mean_slope(ident) + o


@njit(cache=True)
def head_uncertainty(P, head, phi, ident):
    """φᵀPφ / (p0 φᵀφ) of the head at the regressor φ: 1 unexplored, → 0 well known."""
    num = 0.0
    norm = 0.0
    n = phi.shape[0]
    for i in range(n):
        row = 0.0
        for j in range(n):
            row += P[head, i, j] * phi[j]
        num += phi[i] * row
        norm += phi[i] * phi[i]
    return num / (ident.p0 * norm)


@njit(cache=True)
def advance_state(W_I, X_state, phi, ident, du, u_prev, v_prev):
    """The recurrent state after a move that is not learnt from (learning frozen, or no
    excitation): the neurons at the move's start, as :func:`learn_sample` leaves them.

    The hidden layer's state and the run memory are the network's memory, not weights: they
    follow every move whether or not the weights do.
    """
    if abs(du) >= ident.du_min:
        sigma = 1.0 if du > 0.0 else -1.0
        note_move(ident, sigma, u_prev)
        hidden_layer(W_I, X_state, sigma, u_prev, v_prev, ident.u_turn, ident, phi)
        X_state[:] = phi[:X_state.shape[0]]


@njit(cache=True)
def learn_sample(W_I, W_o, P, X_state, phi, Pphi, ident, du, u_prev, v_prev, dv):
    """Learn Δv = ŷ_s(σ)Δu from one move; True if it was a sample.

    Weighted recursive least squares on the head of σ = sgn Δu, target y = Δv/Δu − k̂,
    regressor φ, weight ρ (``turn_weight`` on the first sample after a turning point, else 1):
    g = ρPφ/(λ + ρφᵀPφ), W^o_σ += g (y − φᵀW^o_σ), P_σ = (P_σ − g (Pφ)ᵀ)/λ, each diagonal
    entry then held at p0 or below. The recurrent state advances to this sample's neurons.
    """
    if not (abs(du) >= ident.du_min and math.isfinite(dv)):
        return False
    ident.theta = max(ident.theta, abs(u_prev), abs(v_prev), abs(u_prev + du), abs(v_prev + dv))
    lam = ident.mean_forgetting
    ident.k_num = lam * ident.k_num + du * dv
    ident.k_den = lam * ident.k_den + du * du
    sigma = 1.0 if du > 0.0 else -1.0
    head = 0 if du > 0.0 else 1
    rho = ident.turn_weight if note_move(ident, sigma, u_prev) else 1.0
    hidden_layer(W_I, X_state, sigma, u_prev, v_prev, ident.u_turn, ident, phi)
    n = phi.shape[0]
    if dv / du < -NEGATIVE_SLOPE:
        ident.negative_samples += 1
    ident.max_slope = max(ident.max_slope, dv / du)
    target = dv / du - mean_slope(ident)
    den = ident.forgetting
    err = target
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += P[head, i, j] * phi[j]
        Pphi[i] = acc
        den += rho * phi[i] * acc
        err -= W_o[head, i] * phi[i]
    lam = ident.forgetting
    for i in range(n):
        g = rho * Pphi[i] / den
        W_o[head, i] += g * err
        for j in range(n):
            P[head, i, j] = (P[head, i, j] - g * Pphi[j]) / lam
    for i in range(n):
        if P[head, i, i] > ident.p0:      # forgetting without data would wind P up
            shrink = ident.p0 / P[head, i, i]
            for j in range(n):
                P[head, i, j] *= shrink
                P[head, j, i] *= shrink
    X_state[:] = phi[:X_state.shape[0]]
    ident.samples += 1
    return True


@njit(cache=True)
def _query(W_I, W_o, P, X_state, phi, ident_words, sigma, u, v):
    """(ŷ_s(σ), uncertainty) at (u, v); the record is viewed here from its words, so numba
    writes through to it (a record passed from Python would be a copy)."""
    ident = ident_words.view(IDENTIFIER_STATE)[0]
    hidden_layer(W_I, X_state, sigma, u, v, turning_point(ident, sigma, u), ident, phi)
    head = 0 if sigma > 0.0 else 1
    return head_slope(W_o, head, phi, ident), head_uncertainty(P, head, phi, ident)


@njit(cache=True)
def _learn(W_I, W_o, P, X_state, phi, Pphi, ident_words, du, u_prev, v_prev, dv):
    return learn_sample(W_I, W_o, P, X_state, phi, Pphi, ident_words.view(IDENTIFIER_STATE)[0],
                        du, u_prev, v_prev, dv)


def fixed_slope_input_weights(n_hidden: int, seed: int) -> np.ndarray:
    """W^I (rows σ, u, v, bias, r) of the fixed-weight hidden layer (§4.4).

    Drawn once from ``seed``: signal weights in [−3, 3] (on inputs scaled by Θ), bias
    weights in [−3.5, 0.5], and travel weights in [−12, 12]. The self-feedback of (3.15) puts
    a neuron's fixed point at S ≈ X + W·I with X in (1, 2), so a bias around −1.5 centres it
    on f's steep part; the spread makes the neurons different features of the state. The
    travel weights are the largest because a reversal's slope changes over a small share of
    the range (a tenth of Θ or less): the neurons must resolve the start of a branch.
    """
    rng = np.random.default_rng(seed)
    W_I = np.empty((5, n_hidden))
    W_I[0] = rng.uniform(-2.0, 2.0, n_hidden)
    W_I[1] = rng.uniform(-3.0, 3.0, n_hidden)
    W_I[2] = rng.uniform(-3.0, 3.0, n_hidden)
    W_I[3] = rng.uniform(-3.5, 0.5, n_hidden)
    W_I[4] = rng.uniform(-12.0, 12.0, n_hidden)
    return W_I


class OneSidedSlopeIdentifier:
    """DRNN identifier of the one-sided sensitivity (module docstring).

    Parameters
    ----------
    n_hidden : int
        Hidden self-feedback neurons, >= 1.
    theta : float
        Initial input scale Θ (> 0); it grows to the largest |u|, |v| seen.
    forgetting : float
        λ of the heads' least squares, in (0, 1].
    p0 : float
        Initial covariance of each head, > 0.
    mean_forgetting : float
        Forgetting of the mean slope k̂'s sums, in (0, 1].
    du_min : float
        Moves smaller than this are not learnt from, >= 0.
    seed : int
        Seed of the fixed input weights.
    turn_weight, turn_travel : float
        The first sample after a turning point counts turn_weight >= 1 times, where the run
        it ends spans turn_travel·Θ or more (turn_travel >= 0; module docstring).
    """

    def __init__(self, n_hidden: int = 16, theta: float = 1.0, forgetting: float = 0.99999,
                 p0: float = 100.0, mean_forgetting: float = 0.99995, du_min: float = 1e-9,
                 seed: int = 0, bias: float = 1.0, turn_weight: float = 100.0,
                 turn_travel: float = 0.002) -> None:
        if int(n_hidden) != n_hidden or n_hidden < 1:
            raise ValueError(f"n_hidden = {n_hidden!r} must be an integer >= 1")
        for name, value in (("theta", theta), ("p0", p0)):
            if not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"{name} = {value!r} is outside (0, inf)")
        for name, value in (("forgetting", forgetting), ("mean_forgetting", mean_forgetting)):
            if not 0.0 < value <= 1.0:
                raise ValueError(f"{name} = {value!r} is outside (0, 1]")
        for name, value, low in (("du_min", du_min, 0.0), ("turn_travel", turn_travel, 0.0),
                                 ("turn_weight", turn_weight, 1.0)):
            if not (value >= low and math.isfinite(value)):
                raise ValueError(f"{name} = {value!r} is outside [{low:g}, inf)")
        self.n_hidden, self.seed = int(n_hidden), int(seed)
        self.n_features = self.n_hidden + N_DIRECT
        self.W_I = fixed_slope_input_weights(self.n_hidden, self.seed)
        self.state = record(IDENTIFIER_STATE)
        self.state_words = kernel_argument(self.state)
        s = self.state[0]
        s["bias"], s["forgetting"], s["p0"] = bias, forgetting, p0
        s["mean_forgetting"], s["du_min"] = mean_forgetting, du_min
        s["turn_weight"], s["turn_travel"] = turn_weight, turn_travel
        self.theta0 = float(theta)
        s["theta0"] = self.theta0
        self._phi = np.empty(self.n_features)
        self._Pphi = np.empty(self.n_features)
        self.reset()

    def reset(self) -> None:
        """Output weights 0 (ŷ_s = k̂ = 1), covariance p0·I, recurrent state at rest."""
        n = self.n_features
        self.W_o = np.zeros((2, n))
        self.P = np.stack([np.eye(n), np.eye(n)]) * self.state[0]["p0"]
        self.X = np.full(self.n_hidden, 1.5)
        s = self.state[0]
        # the prior k̂ = 1 weighs as much as a second of 1 mm/s-sized moves
        s["theta"], s["k_num"], s["k_den"], s["samples"] = self.theta0, 1e-3, 1e-3, 0
        s["negative_samples"] = 0
        s["max_slope"] = 1.0
        s["sigma_run"], s["u_turn"] = 0.0, 0.0

    @property
    def mean_slope(self) -> float:
        """k̂, the data's mean slope."""
        return float(mean_slope(self.state[0]))

    @property
    def samples(self) -> int:
        return int(self.state[0]["samples"])

    def sensitivity(self, sigma: float, u: float, v: float) -> float:
        """ŷ_s for a move of sign ``sigma`` from the state (u, v)."""
        return float(_query(self.W_I, self.W_o, self.P, self.X, self._phi, self.state_words,
                            float(sigma), float(u), float(v))[0])

    def uncertainty(self, sigma: float, u: float, v: float) -> float:
        """φᵀPφ/(p0 φᵀφ) of the query (1: nothing seen like it)."""
        return float(_query(self.W_I, self.W_o, self.P, self.X, self._phi, self.state_words,
                            float(sigma), float(u), float(v))[1])

    def learn(self, du: float, u_prev: float, v_prev: float, dv: float) -> bool:
        """Learn from the move Δu from (u_prev, v_prev) that gave Δv; True if it was a sample."""
        return bool(_learn(self.W_I, self.W_o, self.P, self.X, self._phi, self._Pphi,
                           self.state_words, float(du), float(u_prev), float(v_prev), float(dv)))

    def state_dict(self) -> dict:
        s = self.state[0]
        return {"W_o": self.W_o.copy(), "P": self.P.copy(), "X": self.X.copy(),
                "theta": float(s["theta"]), "k_num": float(s["k_num"]), "k_den": float(s["k_den"]),
                "samples": int(s["samples"]), "negative_samples": int(s["negative_samples"]),
                "max_slope": float(s["max_slope"]), "sigma_run": float(s["sigma_run"]),
                "u_turn": float(s["u_turn"])}

    def load_state_dict(self, state: dict) -> None:
        n, m = self.n_features, self.n_hidden
        W_o = np.array(state["W_o"], dtype=float)
        P = np.array(state["P"], dtype=float)
        X = np.array(state["X"], dtype=float)
        if W_o.shape != (2, n) or P.shape != (2, n, n) or X.shape != (m,):
            raise ValueError(f"identifier state has W_o {W_o.shape}, P {P.shape}, X {X.shape}; "
                             f"this identifier needs (2, {n}), (2, {n}, {n}), ({m},)")
        scalars = [float(state[k]) for k in ("theta", "k_num", "k_den")]
        if not all(np.all(np.isfinite(a)) for a in (W_o, P, X, scalars)):
            raise ValueError("identifier state holds non-finite values")
        self.W_o, self.P, self.X = W_o, P, X
        s = self.state[0]
        s["theta"], s["k_num"], s["k_den"] = scalars
        s["samples"] = int(state.get("samples", 0))
        s["negative_samples"] = int(state.get("negative_samples", 0))
        s["max_slope"] = float(state.get("max_slope", 1.0))
        s["sigma_run"] = float(state.get("sigma_run", 0.0))
        s["u_turn"] = float(state.get("u_turn", 0.0))
