r"""Diagonal recurrent neural network (DRNN) of chapters 3–5, with dynamic back-propagation.

Network (3.13–3.15), one linear output, n_h self-feedback sigmoid neurons::

    S_j(k) = X_j(k-1) + Σ_i W^I_ij I_i(k)
    X_j(k) = f(S_j(k)),          f(s) = 0.5 tanh(s) + 1.5            (3.11)
    O(k)   = Σ_j W^o_j X_j(k)

Gradients (4.5a/b) with the recursion (4.6)::

    ∂O/∂W^o_j  = X_j(k)
    ∂O/∂W^I_ij = W^o_j Q_ij(k),   Q_ij(k) = f'(S_j(k)) [I_i(k) + Q_ij(k-1)],  Q(0) = 0

With the weights held fixed, Q is the exact derivative ∂X_j(k)/∂W^I_ij of the whole
trajectory (real-time recurrent learning restricted to the diagonal); while the weights
move it is the usual RTRL approximation.

Size convention
---------------
``n_inputs`` counts **every input node, bias included** (the thesis is inconsistent: it calls
the identifier with inputs u, v(k−1), bias "2×5×1" and the compensator with w, v(k−1), bias
"3×7×1"). We take the figures (4.2, 5.3, eq. 5.23) as the truth: both networks have three
input nodes here, and ``n_l`` in the learning-rate bounds is this count (a larger n_l only
makes the bounds more conservative).

Learning-rate rules are small pure functions below, each citing its equation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "sigmoid", "sigmoid_prime",
    "lr_bound_gradient", "lr_bound_output", "lr_bound_input",
    "lr_identifier", "lr_compensator_thesis", "input_weight_bound", "input_weight_bound_exact",
    "normalised_rate",
    "DiagonalRecurrentNet", "DRNNIdentifier",
]


# ----------------------------------------------------------------------------- activation
def sigmoid(net):
    """f(net) = 0.5 tanh(net) + 1.5 (3.11); 1 < f < 2 (3.12)."""
    return 0.5 * np.tanh(net) + 1.5


def sigmoid_prime(net):
    """f'(net) = 0.5 / cosh²(net) (3.13); 0 < f' <= 0.5 (3.14).

    Computed as 0.5 (1 − tanh²) so large |net| gives 0 instead of a cosh overflow.
    """
    t = np.tanh(net)
    return 0.5 * (1.0 - t * t)


# ----------------------------------------------------------------------------- learning rates
def lr_bound_gradient(grad_norm_sq: float, y_s: float = 1.0) -> float:
    """Supremum of a stable rate: η < 2 / (y_s² ‖∂O/∂W‖²).

    (4.13) with y_s = 1, (5.10) otherwise.
    """
    den = y_s * y_s * grad_norm_sq
    return math.inf if den <= 0.0 else 2.0 / den


def lr_bound_output(n_h: int, y_s: float = 1.0) -> float:
    """η^o < 1 / (2 n_h y_s²) — (4.19a) (y_s = 1), (4.32), (5.17a)."""
    return 1.0 / (2.0 * n_h * y_s * y_s)


def lr_bound_input(n_l: int, n_h: int, w_o_max: float, i_max: float, y_s: float = 1.0) -> float:
    """η^I < 2 / ((n_l + n_h) W^o_max² I_max² y_s²) — (4.19b) (y_s = 1), (5.17b)."""
    den = (n_l + n_h) * w_o_max**2 * i_max**2 * y_s * y_s
    return math.inf if den <= 0.0 else 2.0 / den


def lr_identifier(
    n_l: int, n_h: int, theta: float, omega: float = 0.9
) -> tuple[float, float, float]:
    """Fixed identifier rate (4.22–4.24): returns (sup η̄^o, sup η̄^I, η̄).

    sup η̄^o = 1/(2 n_h) (4.22), sup η̄^I = n_h² / ((n_l + n_h) Θ⁴) (4.23),
    η̄ = Ω min(sup η̄^o, sup η̄^I), 0 < Ω < 1 (4.24). Θ >= max(|O|, I_max).
    """
    if not 0.0 < omega < 1.0:
        raise ValueError(f"Omega must be in (0, 1), got {omega}")
    sup_o = 1.0 / (2.0 * n_h)
    sup_i = n_h**2 / ((n_l + n_h) * theta**4)
    return sup_o, sup_i, omega * min(sup_o, sup_i)


def lr_compensator_thesis(
    n_l: int, n_h: int, theta: float, omega: float = 0.9
) -> tuple[float, float, float]:
    """Compensator rate without identifier (5.31–5.33): returns (sup η̄^o, sup η̄^I, η̄).

    With |*W^I| <= 1/Θ (4.39) substituted in (5.31): sup η̄^o = 1/n_h (5.32a),
    sup η̄^I = 4 n_h² / ((n_l + n_h) Θ⁴) (5.32b), η̄ = Ω min(...) (5.33).
    """
    if not 0.0 < omega < 1.0:
        raise ValueError(f"Omega must be in (0, 1), got {omega}")
    sup_o = 1.0 / n_h
    sup_i = 4.0 * n_h**2 / ((n_l + n_h) * theta**4)
    return sup_o, sup_i, omega * min(sup_o, sup_i)


def input_weight_bound_exact(x_prev: float, u: float, v_prev: float) -> float:
    """|W^I| <= (4 − X(k−1)) / (|u(k)| + |v(k−1)|) (4.38), keeping |S| <= 5 with bias = 1 (4.36)."""
    den = abs(u) + abs(v_prev)
    return math.inf if den == 0.0 else (4.0 - x_prev) / den


def input_weight_bound(theta: float) -> float:
    """|W^I| <= 1/Θ (4.39) with Θ >= max(|u|, |v|, bias) >= 1, hence |W^I| <= 1 (4.40)."""
    return 1.0 / max(1.0, float(theta))


@njit(cache=True)
def normalised_rate(mu: float, grad_norm_sq: float, y_s: float = 1.0, eps: float = 1e-6) -> float:
    """η_k = μ / (ε + y_s² ‖∂O/∂W‖²): (5.10)'s bound scaled by μ/2, so 0 < μ < 2 keeps ΔV < 0.

    With μ = 1 a single step removes the linearised error (deadbeat); ε guards small gradients.
    """
    return mu / (eps + y_s * y_s * grad_norm_sq)


# ----------------------------------------------------------------------------- kernels
# Scalar loops under numba: numpy calls on 3×7 arrays cost ~1 µs each, the whole step here ~0.3 µs.
@njit(cache=True)
def drnn_forward(W_I, W_o, X, S, Q, inp):
    """In place: S = X + I W^I (3.15), Q = f'(S)(I + Q) (4.6), X = f(S) (3.14); returns O (3.13)."""
    n_in, n_h = W_I.shape
    o = 0.0
    for j in range(n_h):
        s = X[j]
        for i in range(n_in):
            s += inp[i] * W_I[i, j]
        t = math.tanh(s)
        fp = 0.5 * (1.0 - t * t)
        for i in range(n_in):
            Q[i, j] = fp * (inp[i] + Q[i, j])
        S[j] = s
        X[j] = 0.5 * t + 1.5
        o += W_o[j] * X[j]
    return o


@njit(cache=True)
def drnn_grad_norm_sq(W_o, X, Q, adapt_input):
    """(‖∂O/∂W^o‖², ‖∂O/∂W^I‖²) from (4.5a/b); the second is 0 for fixed W^I."""
    go = 0.0
    gi = 0.0
    n_in, n_h = Q.shape
    for j in range(n_h):
        go += X[j] * X[j]
        if adapt_input:
            for i in range(n_in):
                g = W_o[j] * Q[i, j]
                gi += g * g
    return go, gi


@njit(cache=True)
def drnn_update(W_I, W_o, X, Q, g, eta_o, eta_i, adapt_input, limit):
    """In place: W^I += η^I g W^o(k) Q (4.12b) with the old W^o, then W^o += η^o g X (4.12a);
    g = y_s·e. Every weight is then projected onto [−limit, limit]; returns max |weight|."""
    n_in, n_h = W_I.shape
    wmax = 0.0
    for j in range(n_h):
        c = eta_i * g * W_o[j] if adapt_input else 0.0
        for i in range(n_in):
            W_I[i, j] = min(limit, max(-limit, W_I[i, j] + c * Q[i, j]))
            wmax = max(wmax, abs(W_I[i, j]))
        W_o[j] = min(limit, max(-limit, W_o[j] + eta_o * g * X[j]))
        wmax = max(wmax, abs(W_o[j]))
    return wmax


# ----------------------------------------------------------------------------- network
class DiagonalRecurrentNet:
    """n_inputs × n_hidden × 1 DRNN with the dynamic back-propagation of chapter 4.

    Parameters
    ----------
    n_inputs : int
        Input nodes, bias included (see module docstring).
    n_hidden : int
        Self-feedback sigmoid neurons n_h.
    init_weight : float
        Uniform initial value of every weight (the thesis: 1e-5).
    input_weights, output_weights : array, optional
        Explicit initial weights, shapes (n_inputs, n_hidden) and (n_hidden,).
    adapt_input_weights : bool
        False gives the chapter-4.4 variant (fixed W^I, adaptive W^o, (4.25–4.30)).
    weight_limit : float
        Projection: every weight is clipped to [−limit, limit] after an update (inf = off).
    """

    def __init__(
        self,
        n_inputs: int = 3,
        n_hidden: int = 5,
        init_weight: float = 1e-5,
        input_weights=None,
        output_weights=None,
        adapt_input_weights: bool = True,
        weight_limit: float = math.inf,
    ) -> None:
        if n_inputs < 1 or n_hidden < 1:
            raise ValueError("n_inputs and n_hidden must be >= 1")
        self.n_inputs, self.n_hidden = int(n_inputs), int(n_hidden)
        self.adapt_input_weights = bool(adapt_input_weights)
        self.weight_limit = float(weight_limit)
        wi = (
            np.full((n_inputs, n_hidden), float(init_weight))
            if input_weights is None
            else np.array(input_weights, dtype=float)
        )
        wo = (
            np.full(n_hidden, float(init_weight))
            if output_weights is None
            else np.array(output_weights, dtype=float)
        )
        if wi.shape != (n_inputs, n_hidden) or wo.shape != (n_hidden,):
            raise ValueError(
                f"weights need shapes {(n_inputs, n_hidden)} and {(n_hidden,)}, "
                f"got {wi.shape} and {wo.shape}"
            )
        self._wi0, self._wo0 = wi.copy(), wo.copy()
        self.W_I, self.W_o = wi, wo
        self.reset_state()

    # -- state
    def reset_state(self) -> None:
        """Zero the recurrent state: X(0) = f(0) = 1.5 (the neuron at rest), Q(0) = 0."""
        self.X = np.full(self.n_hidden, 1.5)
        self.S = np.zeros(self.n_hidden)
        self.Q = np.zeros((self.n_inputs, self.n_hidden))
        self.I = np.zeros(self.n_inputs)
        self.output = 0.0
        self.max_abs_weight = float(max(np.max(np.abs(self.W_o)), np.max(np.abs(self.W_I))))

    def reset(self) -> None:
        """Initial weights and state."""
        self.W_I, self.W_o = self._wi0.copy(), self._wo0.copy()
        self.reset_state()

    # -- forward
    def forward(self, inputs) -> float:
        """Advance one step with input vector I(k); returns O(k) and updates X, S, Q (4.6)."""
        inp = self.I
        for i, x in enumerate(inputs):
            inp[i] = x
        self.output = drnn_forward(self.W_I, self.W_o, self.X, self.S, self.Q, inp)
        return self.output

    def grad_output(self) -> np.ndarray:
        """∂O/∂W^o = X(k) (4.5a)."""
        return self.X

    def grad_input(self) -> np.ndarray:
        """∂O/∂W^I_ij = W^o_j Q_ij(k) (4.5b), shape (n_inputs, n_hidden)."""
        return self.Q * self.W_o[None, :]

    def grad_norm_sq(self) -> tuple[float, float]:
        """(‖∂O/∂W^o‖², ‖∂O/∂W^I‖²); the second is 0 when W^I is fixed."""
        return drnn_grad_norm_sq(self.W_o, self.X, self.Q, self.adapt_input_weights)

    # -- learning
    def update(self, error: float, eta_o: float, eta_i: float = 0.0, y_s: float = 1.0) -> None:
        """Steepest descent on ½e² with e = target − O (4.12a/b; 5.9a/b with y_s).

        W^o += η^o y_s e X,   W^I += η^I y_s e W^o(k) Q  (W^o before its own update),
        then the projection onto [−weight_limit, weight_limit].
        """
        self.max_abs_weight = drnn_update(
            self.W_I,
            self.W_o,
            self.X,
            self.Q,
            y_s * error,
            eta_o,
            eta_i,
            self.adapt_input_weights,
            self.weight_limit,
        )

    def weight_norm(self) -> float:
        """max |weight| (the sup-norm the projection bounds)."""
        return float(max(np.max(np.abs(self.W_o)), np.max(np.abs(self.W_I))))

    # -- persistence
    def state_dict(self) -> dict:
        """Weights and recurrent state as float64 arrays (W_I, W_o, X, S, Q)."""
        return {
            "W_I": self.W_I.copy(),
            "W_o": self.W_o.copy(),
            "X": self.X.copy(),
            "S": self.S.copy(),
            "Q": self.Q.copy(),
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`; ValueError on wrong shapes or non-finite weights."""
        wi = np.array(state["W_I"], dtype=float)
        wo = np.array(state["W_o"], dtype=float)
        if wi.shape != (self.n_inputs, self.n_hidden) or wo.shape != (self.n_hidden,):
            raise ValueError(
                f"state has W_I {wi.shape}, W_o {wo.shape}; this net needs "
                f"{(self.n_inputs, self.n_hidden)} and {(self.n_hidden,)}"
            )
        if not (np.all(np.isfinite(wi)) and np.all(np.isfinite(wo))):
            raise ValueError("state holds non-finite weights")
        x = np.array(state.get("X", np.full(self.n_hidden, 1.5)), dtype=float)
        q = np.array(state.get("Q", np.zeros((self.n_inputs, self.n_hidden))), dtype=float)
        if x.shape != (self.n_hidden,) or q.shape != (self.n_inputs, self.n_hidden):
            raise ValueError(f"state has X {x.shape}, Q {q.shape}; wrong network size")
        s_ = np.array(state.get("S", np.zeros(self.n_hidden)), dtype=float)
        if s_.shape != (self.n_hidden,):
            raise ValueError(f"state has S {s_.shape}; this net needs {(self.n_hidden,)}")
        self.W_I, self.W_o, self.X, self.S, self.Q = wi, wo, x, s_, q


def fixed_input_weights(
    n_inputs: int, n_hidden: int, theta: float, spread: bool = True, bias_index: int | None = -1
) -> np.ndarray:
    """Input weights for the fixed-W^I identifier obeying |W^I| <= 1/Θ (4.39–4.40).

    ``spread=False`` is the thesis's choice: every signal weight equal to 1/Θ and the bias
    weight 1 (4.33) — all neurons then stay identical. ``spread=True`` (our default) keeps
    the bound but gives neuron j the signal weight (j+1)/n_h · 1/Θ and bias weights spread
    over [−1, 1], so the n_h neurons are different features of the input history.
    """
    b = input_weight_bound(theta)
    wi = np.zeros((n_inputs, n_hidden))
    sig = [i for i in range(n_inputs) if bias_index is None or i != bias_index % n_inputs]
    if spread:
        scale = b * (np.arange(1, n_hidden + 1) / n_hidden)
        for i in sig:
            wi[i] = scale
        if bias_index is not None:
            wi[bias_index] = np.linspace(-1.0, 1.0, n_hidden) if n_hidden > 1 else 1.0
    else:
        for i in sig:
            wi[i] = b
        if bias_index is not None:
            wi[bias_index] = 1.0
    return wi


__all__.append("fixed_input_weights")


NORMALISED_MU = 1.6
"""μ of the identifier's normalised rate: the max learning error of Table 4.1 over the last
of 3 periods is 0.064 / 0.059 % of the range (A = 1 / 4) with μ = 1.0 and 0.040 / 0.037 %
with 1.6 (measured); (4.13) needs 0 < μ < 2."""


class DRNNIdentifier:
    """DRNNI of fig. 4.2: inputs [u(k), v(k−1), bias], output y_m(k) ≈ v(k), error e_m = v − y_m.

    Parameters
    ----------
    variant : {"adaptive", "fixed"}
        "adaptive": W^I and W^o learn (4.12a/b), rate (4.24);
        "fixed": W^I fixed by :func:`fixed_input_weights`, W^o learns (4.30), rate (4.22).
    n_hidden : int
        5 in the thesis.
    theta : float
        Θ >= max(|u|, |v|, |O|, bias) of (4.22–4.24, 4.39).
    omega : float
        Ω of (4.24).
    learning_rate : {"thesis", "normalised"}
        "thesis": the fixed η̄ above; "normalised": η_k = μ / (ε + ‖∂O/∂W‖²) (4.13 scaled).
    mu : float
        μ of the normalised rate (0 < μ < 2).
    spread_input_weights : bool
        See :func:`fixed_input_weights` (fixed variant only).
    """

    def __init__(
        self,
        variant: str = "fixed",
        n_hidden: int = 5,
        theta: float = 4.0,
        omega: float = 0.9,
        bias: float = 1.0,
        init_weight: float = 1e-5,
        learning_rate: str = "thesis",
        mu: float = 1.0,
        eps: float = 1e-6,
        spread_input_weights: bool = True,
        weight_limit: float = 1e3,
    ) -> None:
        if variant not in ("adaptive", "fixed"):
            raise ValueError(f"variant must be 'adaptive' or 'fixed', got {variant!r}")
        if learning_rate not in ("thesis", "normalised"):
            raise ValueError(
                f"learning_rate must be 'thesis' or 'normalised', got {learning_rate!r}"
            )
        self.variant, self.learning_rate = variant, learning_rate
        self.theta, self.omega, self.bias = float(theta), float(omega), float(bias)
        self.mu, self.eps = float(mu), float(eps)
        n_in = 3
        wi = None
        if variant == "fixed":
            wi = fixed_input_weights(n_in, n_hidden, self.theta, spread=spread_input_weights)
        self.net = DiagonalRecurrentNet(
            n_in,
            n_hidden,
            init_weight,
            input_weights=wi,
            adapt_input_weights=(variant == "adaptive"),
            weight_limit=weight_limit,
        )
        if variant == "fixed":
            self.eta = lr_identifier(n_in, n_hidden, self.theta, omega)[0] * omega
        else:
            self.eta = lr_identifier(n_in, n_hidden, self.theta, omega)[2]
        self.reset()

    @classmethod
    def for_data(
        cls,
        u,
        v,
        variant: str = "fixed",
        learning_rate: str = "normalised",
        mu: float = NORMALISED_MU,
    ) -> DRNNIdentifier:
        """The Table 4.1 identifier for the signals ``u``, ``v`` it will learn.

        2×5×1 as in the thesis, Θ = max(1, |u|, |v|) as Theorem 4.1 requires, fixed input
        weights all at the bound (4.39) (spreading them changed the metric by < 0.001 % of
        the range, measured).
        """
        theta = max(1.0, float(np.max(np.abs(u))), float(np.max(np.abs(v))))
        return cls(
            variant=variant,
            n_hidden=5,
            theta=theta,
            learning_rate=learning_rate,
            mu=mu,
            spread_input_weights=False,
        )

    def reset(self) -> None:
        self.net.reset()
        self.v_prev = 0.0
        self.y_m = 0.0
        self.error = 0.0

    def predict(self, u: float) -> float:
        """y_m(k) from u(k) and the stored v(k−1) (a-priori, before learning from v(k))."""
        self.y_m = self.net.forward([float(u), self.v_prev, self.bias])
        return self.y_m

    def learn(self, v: float) -> float:
        """Train on e_m = v(k) − y_m(k) (4.3) and store v(k) for the next input; returns e_m."""
        e = float(v) - self.y_m
        if self.learning_rate == "thesis":
            eta_o = eta_i = self.eta
        else:
            go, gi = self.net.grad_norm_sq()
            eta_o = eta_i = normalised_rate(self.mu, go + gi, 1.0, self.eps)
        self.net.update(e, eta_o, eta_i if self.variant == "adaptive" else 0.0)
        self.v_prev = float(v)
        self.error = e
        return e

    def step(self, u: float, v: float) -> float:
        """predict(u) then learn(v); returns y_m(k)."""
        y = self.predict(u)
        self.learn(v)
        return y

    def sensitivity(self) -> float:
        """y_s(k) ≈ ∂y_m/∂u(k) = Σ_j W^o_j f'(S_j(k)) W^I_1j (5.25) at the last forward step."""
        n = self.net
        return float(np.sum(n.W_o * sigmoid_prime(n.S) * n.W_I[0]))
