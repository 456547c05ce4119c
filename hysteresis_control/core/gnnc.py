"""Gaussian network controller (GNNC) of chapter 6, discrete form of section 6.4.

Two objects, one job each:

* :class:`GaussianLattice` — the radial Gaussian network f_A(x) = Σ ĉ_i g(x − ξ_i) on a
  regular mesh (6.22–6.23), sized by the rules of sections 6.2–6.3 (6.28–6.31), with the
  truncated evaluation and the weight update (6.32) in one numba kernel.
* :class:`GaussianNetworkController` — the 12-step procedure of section 6.4: error state,
  sliding surface s, dead-zone error s_Δ, modulation m, the sliding, adaptive and
  feedback components and their blend w (6.15), then the adaptation of ĉ (6.32) and ĥ
  (step 11).

Each equation is written once, in a numba kernel, on named state: numpy structured records
(:data:`LATTICE`; :data:`CONTROLLER`, made of :data:`PARAMETERS` and :data:`STATE`) that the
Python objects own and the kernels read and write field by field, so nothing is copied or
kept in sync. Run with ``NUMBA_DISABLE_JIT=1``, the same kernels are the plain-Python
reference that the tests pin the compiled ones to.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np

from .records import check_range, field, field_views, kernel_argument

__all__ = ["GaussianLattice", "GaussianNetworkController", "LATTICE", "PARAMETERS", "STATE",
           "CONTROLLER"]

#: Records pad every per-axis field to this many axes (a padding axis has one node, mesh
#: step 0 and the factor 1), so one compiled kernel serves plant orders 1–3; a 4-D lattice
#: would already need 31⁴ ≈ 9·10⁵ nodes.
MAX_DIM = 3

#: Geometry of a lattice: nodes per axis, lowest node ξ and mesh step Δ per axis, the
#: exponent a = πσ_v² of (6.23), the truncation radius l in mesh steps (6.30) and the bound
#: c_max on |ĉ_i|.
LATTICE = np.dtype([
    ("count", np.int64, MAX_DIM),
    ("low", np.float64, MAX_DIM),
    ("delta", np.float64, MAX_DIM),
    ("a", np.float64),
    ("radius", np.int64),
    ("c_max", np.float64),
])

#: Parameters of the controller kernel: plant order n, sample time t_s, the gains (the five
#: live ones first), the coefficients Λ of s (6.6) and the inverse weights 1/w_i of r (6.21).
PARAMETERS = np.dtype([
    ("order", np.int64),
    ("ts", np.float64),
    ("k_d", np.float64),
    ("k_a", np.float64),
    ("k_sl", np.float64),
    ("phi", np.float64),
    ("gamma", np.float64),
    ("psi", np.float64),
    ("h_min", np.float64),
    ("h_max", np.float64),
    ("Lambda", np.float64, MAX_DIM),
    ("w_inv", np.float64, MAX_DIM),
])

#: The quantities of the last step, in the order :meth:`GaussianNetworkController.diagnostics`
#: reports them.
DIAGNOSTICS = ("w", "s", "s_delta", "r", "m", "u_pd", "u_ad", "u_sl", "a_r", "h_hat")

#: State of the controller kernel: the samples the backward differences need (y(k), …,
#: y(k − n + 1) and x_d(k), …, x_d(k − n)), how many have been seen (at most n + 1), the
#: state x(k) and error state x̃(k) of step 1, and the :data:`DIAGNOSTICS` (ĥ among them).
STATE = np.dtype([
    ("y_past", np.float64, MAX_DIM),
    ("x_d_past", np.float64, MAX_DIM + 1),
    ("seen", np.int64),
    ("x", np.float64, MAX_DIM),
    ("x_tilde", np.float64, MAX_DIM),
] + [(name, np.float64) for name in DIAGNOSTICS])

#: Everything the controller kernel reads and writes but the lattice, in one record.
CONTROLLER = np.dtype([("parameters", PARAMETERS), ("state", STATE)])


@numba.njit(cache=True, nogil=True)
def _evaluate_and_adapt(c_hat, lattice_words, x, rate):
    r"""u_ad = Σ ĉ_i g(x − ξ_i) (6.22) over the nodes within l mesh steps of x, then
    ĉ_i += rate·g(x − ξ_i) (6.32), projected onto |ĉ_i| <= c_max.

    The Gaussian (6.23) is separable, :math:`e^{-a d^2} = \prod_j e^{-a (x_j - \xi_j)^2}`,
    so the per-axis factors are computed once (2l + 1 exponentials per axis at most) and the
    box of the ∞-norm truncation (6.31) is visited as their products. u_ad uses the weights
    before the update, as step 6 precedes step 10 in section 6.4.
    """
    geo = lattice_words.view(LATTICE)[0]
    a, radius, c_max = geo["a"], geo["radius"], geo["c_max"]
    count, low, delta = geo["count"], geo["low"], geo["delta"]
    factor = np.ones((MAX_DIM, 2 * radius + 2))        # g's factor of axis j at node first[j] + i
    first = np.zeros(MAX_DIM, dtype=np.int64)
    within = np.ones(MAX_DIM, dtype=np.int64)     # nodes of axis j within l steps of x_j
    for j in range(MAX_DIM):
        if delta[j] == 0.0:
            continue
        position = (x[j] - low[j]) / delta[j]       # in mesh steps from the lowest node
        lo = max(0, int(math.ceil(position - radius)))
        hi = min(count[j] - 1, int(math.floor(position + radius)))
        if hi < lo:
            return 0.0  # x is farther than the truncation radius from every node
        first[j] = lo
        within[j] = hi - lo + 1
        for i in range(within[j]):
            d = x[j] - (low[j] + (lo + i) * delta[j])
            factor[j, i] = math.exp(-a * d * d)
    u_ad = 0.0
    stride0, stride1 = count[1] * count[2], count[2]  # C order of c_hat
    for i0 in range(within[0]):
        g0 = factor[0, i0]
        node0 = (first[0] + i0) * stride0
        for i1 in range(within[1]):
            g01 = g0 * factor[1, i1]
            node01 = node0 + (first[1] + i1) * stride1
            for i2 in range(within[2]):
                g = g01 * factor[2, i2]
                node = node01 + first[2] + i2
                c = c_hat[node]
                u_ad += c * g
                if rate != 0.0:
                    c_hat[node] = _clip(c + rate * g, -c_max, c_max)
    return u_ad


class GaussianLattice:
    r"""Radial Gaussian network on a regular mesh, sized by sections 6.2–6.3.

    .. math::

        f_A(\mathbf x) = \sum_{i=1}^{N} \hat c_i\, g(\mathbf x - \xi_i),\qquad
        g(\mathbf x - \xi) = \exp(-\pi\sigma_v^2\,\lVert\mathbf x-\xi\rVert^2)  \quad (6.22, 6.23)

    with :math:`\sigma_v^2 = \pi\beta^2` (6.28) and mesh :math:`\Delta = 1/(2\theta\beta)`
    (6.29). The approximation region is the box
    :math:`A = \prod_i [x_{0,i} - m_i\Delta,\ x_{0,i} + m_i\Delta]`; the nodes fill
    Γ, A grown by the truncation distance :math:`\rho = l\Delta` (6.31), so there are
    :math:`N = \prod_i [2(m_i + l) + 1]` of them. The thesis's 2-D network (β = 2, θ = 2,
    Δ = 0.125, l = 4, σ_v² = 4π) has N = 961 = 31² exactly for m_1 = m_2 = 11, i.e.
    A = [−1.375, 1.375]² — the smallest mesh-aligned box that holds the unit-amplitude
    references of chapter 7 (|x|, |ẋ| <= 1) with a margin for the transient.

    Truncation: only the nodes with :math:`\lVert\mathbf x-\xi_i\rVert_\infty \le l\Delta`
    are evaluated (the ∞-norm of (6.31); at most (2l + 1)^n nodes instead of N). The
    neglected tail is bounded by :meth:`truncation_bound`.

    Parameters
    ----------
    dimension : int
        n, the number of state components fed to the network (1–3).
    beta : float
        β > 0, smoothness (band) parameter of (6.28)–(6.29).
    theta : float
        θ >= 1, oversampling parameter of (6.29).
    truncation : int
        l >= 1, truncation radius in mesh steps; (6.30) requires l >= √((n−1)/(2πσ_v²)).
    region_nodes : int or tuple of int
        m_i >= 0, half-width of A in mesh steps, per axis (one int: all axes).
    center : tuple of float, optional
        x₀, the centre of A and of the lattice (default: the origin).
    c_max : float
        Bound on |ĉ_i| enforced after every update (projection), > 0.

    Attributes
    ----------
    weights : ndarray, shape (N,)
        The output weights ĉ_i, in the C order of the node grid (:meth:`nodes`).
    geometry : ndarray of :data:`LATTICE`, shape (1,)
        The lattice as the kernel reads it, built once from the parameters; the sizing
        attributes (``delta``, ``shape``, ``size``, ...) describe it and are not to be set.
    geometry_words : ndarray of float64
        The same bytes, as the kernels take them.
    """

    def __init__(self, dimension: int = 2, beta: float = 2.0, theta: float = 2.0,
                 truncation: int = 4, region_nodes: int | Sequence[int] = 11,
                 center: Sequence[float] | None = None, c_max: float = 100.0) -> None:
        if not 1 <= int(dimension) <= MAX_DIM or int(dimension) != dimension:
            raise ValueError(f"dimension must be an integer in [1, {MAX_DIM}], got {dimension}")
        n = int(dimension)
        check_range("beta", beta, 0.0, math.inf, low_open=True)
        check_range("theta", theta, 1.0, math.inf)
        check_range("c_max", c_max, 0.0, math.inf, low_open=True)
        m = (region_nodes,) * n if np.ndim(region_nodes) == 0 else tuple(region_nodes)
        if len(m) != n or any(int(mi) != mi or mi < 0 for mi in m):
            raise ValueError(f"region_nodes must be {n} integers >= 0, got {region_nodes!r}")
        center = (0.0,) * n if center is None else tuple(float(c) for c in center)
        if len(center) != n or not all(math.isfinite(c) for c in center):
            raise ValueError(f"center must be {n} finite floats, got {center!r}")
        self.dimension, self.beta, self.theta = n, float(beta), float(theta)
        self.sigma_v2 = math.pi * self.beta ** 2                      # (6.28)
        self.delta = 1.0 / (2.0 * self.theta * self.beta)             # (6.29)
        l_min = math.sqrt((n - 1) / (2.0 * math.pi * self.sigma_v2))  # (6.30)
        if int(truncation) != truncation or truncation < max(1.0, l_min):
            raise ValueError(f"truncation must be an integer >= max(1, {l_min:.3g}) (6.30), "
                             f"got {truncation}")
        self.truncation = int(truncation)
        self.region_nodes = tuple(int(mi) for mi in m)
        self.center = center
        self.c_max = float(c_max)
        self.shape = tuple(2 * (mi + self.truncation) + 1 for mi in self.region_nodes)  # (6.31)
        self.size = int(np.prod(self.shape))
        self.geometry = np.zeros(1, LATTICE)
        geo = self.geometry[0]
        geo["count"] = 1
        geo["count"][:n] = self.shape
        geo["low"][:n] = [c - (mi + self.truncation) * self.delta
                          for c, mi in zip(center, self.region_nodes)]
        geo["delta"][:n] = self.delta
        geo["a"] = math.pi * self.sigma_v2  # the exponent of (6.23)
        geo["radius"] = self.truncation
        geo["c_max"] = self.c_max
        self.geometry_words = kernel_argument(self.geometry)
        self.weights = np.zeros(self.size)

    def nodes(self) -> np.ndarray:
        """All centres ξ_i, shape (N, n), in the order of :attr:`weights` (C order)."""
        low = self.geometry[0]["low"]
        axes = [low[j] + self.delta * np.arange(self.shape[j]) for j in range(self.dimension)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, self.dimension)

    def gaussian(self, x: np.ndarray) -> np.ndarray:
        """g(x − ξ_i) of (6.23) for every node, untruncated, shape (N,): the definition, for
        inspection and as the tests' second reader of the kernel."""
        d2 = np.sum((self.nodes() - np.asarray(x, dtype=float)) ** 2, axis=-1)
        return np.exp(-math.pi * self.sigma_v2 * d2)

    def evaluate(self, x: Sequence[float], scale: float = 0.0) -> float:
        """Truncated f_A(x) (6.22) with the current weights, then ĉ_i += scale·g(x − ξ_i) (6.32).

        Pass ``scale = −ts·k_a·(1 − m)·s_Δ`` for the update of section 6.4 step 10; the
        returned value uses the weights from before the update.
        """
        padded = np.zeros(MAX_DIM)
        padded[:self.dimension] = x
        return _evaluate_and_adapt(self.weights, self.geometry_words, padded, float(scale))

    def truncation_bound(self) -> float:
        r"""Upper bound on :math:`\sum_{\text{excluded } i} g(\mathbf x-\xi_i)` for any x.

        With :math:`a = \pi\sigma_v^2` and ρ = lΔ, the 1-D tail beyond ρ is at most
        :math:`T = 2e^{-a\rho^2}/(1-e^{-2a\rho\Delta})` (geometric majorant) and a full 1-D
        row sums to at most :math:`S = 1 + \sqrt{\pi/a}/\Delta` (unimodal sum vs. integral).
        A node is excluded when one coordinate is farther than ρ, so the union bound gives
        :math:`n\,T\,S^{n-1}`. Times max|ĉ_i| it bounds the truncation error ε₃ of (6.27).
        """
        a, d, n = math.pi * self.sigma_v2, self.delta, self.dimension
        rho = self.truncation * d
        tail = 2.0 * math.exp(-a * rho * rho) / (1.0 - math.exp(-2.0 * a * rho * d))
        row = 1.0 + math.sqrt(math.pi / a) / d
        return n * tail * row ** (n - 1)

    def reset(self) -> None:
        """ĉ(0) = 0: no prior knowledge of the plant's nonlinearity."""
        self.weights[:] = 0.0


@numba.njit(cache=True, nogil=True)
def _sat(q):
    """sat(q): q on [−1, 1], ±1 beyond (the saturation of (6.18), (6.19), (6.25))."""
    return 1.0 if q > 1.0 else (-1.0 if q < -1.0 else q)


@numba.njit(cache=True, nogil=True)
def _clip(value, low, high):
    """Projection of ``value`` onto [low, high]."""
    return min(high, max(low, value))


@numba.njit(cache=True, nogil=True)
def _push(past, sample, length):
    """Shift ``sample`` into the newest-first history ``past[:length]``."""
    for i in range(length - 1, 0, -1):
        past[i] = past[i - 1]
    past[0] = sample


@numba.njit(cache=True, nogil=True)
def _backward_derivative(past, j, seen, ts):
    r"""The j-th backward difference quotient of step 1,
    :math:`\nabla^j v(k)/t_s^j = t_s^{-j}\sum_{i=0}^{j} (-1)^i \binom{j}{i} v(k-i)`,
    from the newest-first samples ``past``; 0 until j + 1 samples have been ``seen`` (an
    invented past would put an impulse of x_d(1)/t_s^n into x_d^(n) at k = 1)."""
    if seen <= j:
        return 0.0
    difference = past[0]
    binomial = 1.0
    for i in range(1, j + 1):
        binomial = binomial * (j - i + 1) / i
        difference += (-binomial if i % 2 else binomial) * past[i]
    per_ts = 1.0 / ts
    for _ in range(j):
        difference *= per_ts
    return difference


@numba.njit(cache=True, nogil=True)
def _dot(a, b):
    """aᵀb of two vectors of equal length, summed in index order."""
    total = a[0] * b[0]
    for j in range(1, len(a)):
        total += a[j] * b[j]
    return total


@numba.njit(cache=True, nogil=True)
def _gnnc_step(controller_words, lattice_words, c_hat, x_d, y, adapt):
    """Steps 1–11 of section 6.4 on the :data:`CONTROLLER` record's parameters and state;
    returns w(k) (see :class:`GaussianNetworkController`). Without ``adapt``, steps 10 and 11
    are skipped: ĉ and ĥ stay as they are."""
    controller = controller_words.view(CONTROLLER)[0]
    par, state = controller["parameters"], controller["state"]
    if not (math.isfinite(x_d) and math.isfinite(y)):
        return state["w"]
    n, ts, Lambda, w_inv = par["order"], par["ts"], par["Lambda"], par["w_inv"]
    k_d, k_a, k_sl, phi, psi = par["k_d"], par["k_a"], par["k_sl"], par["phi"], par["psi"]
    y_past, x_d_past, x, x_tilde = state["y_past"], state["x_d_past"], state["x"], state["x_tilde"]
    _push(y_past, y, n)
    _push(x_d_past, x_d, n + 1)
    seen = state["seen"] = min(state["seen"] + 1, n + 1)
    # Step 1: x = [y, ∇y/t_s, …, ∇^(n−1)y/t_s^(n−1)], likewise x_d; x̃ = x − x_d.
    for j in range(n):
        x[j] = _backward_derivative(y_past, j, seen, ts)
        x_tilde[j] = x[j] - _backward_derivative(x_d_past, j, seen, ts)
    x_d_n = _backward_derivative(x_d_past, n, seen, ts)          # x_d^(n)
    s = _dot(Lambda[:n], x_tilde[:n])                            # step 2, (6.6)
    a_r = _dot(Lambda[:n - 1], x_tilde[1:n]) - x_d_n             # (6.11), λ_v = [0, Λ_0, …]
    r = abs(x[0]) * w_inv[0]                                     # (6.21): p = ∞, x₀ = 0
    for j in range(1, n):
        r = max(r, abs(x[j]) * w_inv[j])
    s_delta = s - phi * _sat(s / phi)                            # step 3, (6.25)
    m = max(0.0, _sat((r - 1.0) / psi))                          # step 4, (6.19)
    u_sl = -k_sl * _sat(s / phi)                                 # step 5, (6.18)
    # Steps 6 and 10 share one pass over the lattice: u_ad from ĉ(k), then ĉ(k + 1).
    rate = -ts * k_a * (1.0 - m) * s_delta if adapt else 0.0     # step 10, (6.32)
    u_ad = _evaluate_and_adapt(c_hat, lattice_words, x, rate)    # step 6, (6.22)
    h_hat = state["h_hat"]
    u_pd = -k_d * s - h_hat * a_r                                # step 7, (6.16)
    w = u_pd + (1.0 - m) * u_ad + m * u_sl                       # step 8, (6.15)
    if adapt:                                                    # step 11, (6.17)
        h_hat = h_hat + ts * par["gamma"] * s_delta * a_r
        state["h_hat"] = _clip(h_hat, par["h_min"], par["h_max"])
    state["w"], state["s"], state["s_delta"], state["r"], state["m"] = w, s, s_delta, r, m
    state["u_pd"], state["u_ad"], state["u_sl"], state["a_r"] = u_pd, u_ad, u_sl, a_r
    return w


def _parameter(doc: str, low: float | None = None, low_open: bool = False) -> field:
    """A field of the controller's :data:`PARAMETERS` record, as an attribute of the same name.

    With a lower bound it is live (a ROS parameter may set it; range-checked, effective on the
    next step); without one it is fixed at construction, as the lattice and Λ are built on it.
    """
    return field(doc, low=low, low_open=low_open, fixed=low is None)


class GaussianNetworkController:
    r"""GNNC of chapter 6 for a plant of order n = 2 or 3, procedure of section 6.4.

    At step k, from y(k) and x_d(k):

    1. error state :math:`\tilde{\mathbf x} = \mathbf x - \mathbf x_d` with
       :math:`\mathbf x = [y, \nabla y/t_s, \dots, \nabla^{n-1}y/t_s^{n-1}]` (backward
       differences; the thesis's listing repeats the first difference for the last
       component, a typo for :math:`\nabla^{n-1}`), likewise for x_d;
    2. :math:`s = \Lambda^T\tilde{\mathbf x}`, :math:`\Lambda^T = [\lambda^{n-1}, \dots, 1]`,
       the binomial coefficients of :math:`(p+\lambda)^{n-1}` (6.6);
    3. :math:`s_\Delta = s - \Phi\,\mathrm{sat}(s/\Phi)` (6.25);
    4. :math:`m = \max(0, \mathrm{sat}((r-1)/\Psi))` (6.19), r the weighted ∞-norm (6.21);
    5. :math:`u_{sl} = -k_{sl}\,\mathrm{sat}(s/\Phi)` (6.18);
    6. :math:`u_{ad} = \sum\hat c_i g(\mathbf x - \xi_i)` (6.22);
    7. :math:`u_{pd} = -k_d s - \hat h a_r^{(n)}`,
       :math:`a_r^{(n)} = \lambda_v^T\tilde{\mathbf x} - x_d^{(n)}` (6.16, 6.11), with
       :math:`x_d^{(n)} = \nabla^n x_d/t_s^n` from the samples seen (any reference source works);
    8. :math:`w = u_{pd} + (1-m)u_{ad} + m\,u_{sl}` (6.15), returned;
    10. :math:`\hat c_i \mathrel{-}= t_s k_a (1-m) s_\Delta g_i` (6.32), then |ĉ_i| <= c_max;
    11. :math:`\hat h \mathrel{+}= t_s\gamma\,\mathrm{sgn}(\hat h)\, s_\Delta a_r^{(n)}`,
        then ĥ projected onto [h_min, h_max].

    Choices the thesis leaves open (and why):

    * **Sign of step 11.** With the thesis's own :math:`a_r^{(n)}` (6.11) the error
      dynamics are :math:`h\dot s = -k_d s - (\hat h - h)a_r^{(n)} + \dots`, so the
      Lyapunov function :math:`hs^2/2 + (\hat h-h)^2/2\gamma` decreases only for
      :math:`\dot{\hat h} = +\gamma s a_r^{(n)}`; the printed minus sign (6.17) belongs to
      [52]'s convention :math:`a_r = x_d^{(n)} - \dots`, of opposite sign. We use the
      consistent sign, and s_Δ instead of s (the dead zone of (6.24)), so ĥ does not
      drift on the compensator residual e that the boundary layer Φ is meant to absorb.
      The projection keeps ĥ >= h_min > 0, so sgn(ĥ) = 1.
    * **λ = 10 rad/s.** Below λ the tracking error is :math:`\tilde x \approx s/\lambda^{n-1}`,
      and adaptation stops once |s| <= Φ, so the error floor is about Φ/λ^{n−1}
      (5·10⁻⁴ for n = 2); λ must stay well under the s-loop bandwidth k_d/h (≈ 110 rad/s
      for example 7.1) so the backward differences' lag does not matter.
    * **γ = 1.** ĥ is a feedforward gain on ẍ_d ~ 1; γ = 1 moves it by O(0.1) per
      reference period at |s_Δ| ~ 10⁻², slow next to the s loop.
    * **ĥ(0) = 1, ĥ ∈ [0.01, 100].** A blind unit guess of the high-frequency inverse gain
      1/b (the chapter-7 plants have 1/b ≈ 0.91 and 0.5 behind an ideal compensator); the
      positive lower bound keeps sgn(ĥ) = sgn(h) > 0, which the derivation assumes.
    * **A, x₀ = 0, p = ∞, w_i = m_iΔ/(1+Ψ), Ψ = 0.2.** A = {r <= 1+Ψ} is then exactly the
      network's box A of section 6.3, so the sliding mode takes over (m = 1) precisely
      where the network has no nodes left to approximate with; Ψ = 0.2 gives a transition
      band of 0.23 (about two mesh steps) and leaves A_d = {r <= 1} ⊃ [−1.14, 1.14]^n,
      which contains the chapter-7 trajectories.
    * **ĉ(0) = 0, |ĉ_i| <= 100.** No prior model; the bound (projection) keeps u_ad finite
      (the lattice row sum is ≈ 5 for the thesis's 2-D mesh, so |u_ad| <= ~500).
    * **Start-up.** A backward difference of order j is taken as 0 until j + 1 samples
      have been seen: differencing against an invented past (zeros, or copies of the
      first sample) would put an impulse of size x_d(1)/t_s^n into x_d^(n) at k = 1.
    * **Non-finite input.** A NaN/inf y or x_d is ignored: w of the last valid step is
      held and nothing adapts.
    * **Paused adaptation.** ``step(x_d, y, adapt=False)`` computes w as usual and skips
      steps 10 and 11, for the steps whose data say nothing about the plant: the actuator
      at a limit (anti-windup: Åström–Hägglund's conditional integration, applied to the
      adaptive laws), the loop's safe state, a stale real-time tick
      (:mod:`hysteresis_control.core.safety`).

    Parameters
    ----------
    order : int
        Plant order n, 2 or 3.
    k_d : float
        Feedback gain k_d of (6.16), > 0 (thesis: 100 for n = 2, 220 for n = 3).
    k_a : float
        Adaptation rate k_a of (6.32), >= 0 (thesis: 50, 50, 0.01, 10).
    k_sl : float
        Sliding gain k_sl of (6.18), >= 0 (thesis: 10, 10, 20, 30).
    phi : float
        Boundary-layer width Φ of (6.18)/(6.25), > 0 (thesis: 0.005).
    lam : float
        λ of Λ and λ_v (steps 2 and 7), rad/s, > 0.
    gamma : float
        Adaptation rate γ of ĥ (6.17), >= 0.
    psi : float
        Transition width Ψ of (6.19), > 0.
    h_hat0, h_min, h_max : float
        ĥ(0) and its projection interval, 0 < h_min <= h_hat0 <= h_max.
    beta, theta, truncation, region_nodes, c_max :
        Network sizing, see :class:`GaussianLattice` (thesis: β = 2, θ = 2, l = 4; m_i = 11).
    ts : float
        Sample time t_s in s, > 0 (1e-3).

    Attributes
    ----------
    lattice : GaussianLattice
        The network of u_ad; its ``weights`` are ĉ.
    k_d, k_a, k_sl, phi, gamma : float
        The live gains: setting one takes effect on the next step.
    order, ts, psi, h_min, h_max : float
        Fixed at construction.
    """

    k_d = _parameter("feedback gain k_d of (6.16)", 0.0, low_open=True)
    k_a = _parameter("adaptation rate k_a of (6.32)", 0.0)
    k_sl = _parameter("sliding gain k_sl of (6.18)", 0.0)
    phi = _parameter("boundary layer Φ of (6.18), (6.25)", 0.0, low_open=True)
    gamma = _parameter("adaptation rate γ of ĥ (6.17)", 0.0)
    order = field("plant order n", kind=int, fixed=True)
    ts = _parameter("sample time t_s, s")
    psi = _parameter("transition width Ψ of the modulation (6.19)")
    h_min = _parameter("lower projection bound of ĥ")
    h_max = _parameter("upper projection bound of ĥ")

    def __init__(self, order: int = 2, k_d: float = 100.0, k_a: float = 50.0, k_sl: float = 10.0,
                 phi: float = 0.005, lam: float = 10.0, gamma: float = 1.0, psi: float = 0.2,
                 h_hat0: float = 1.0, h_min: float = 0.01, h_max: float = 100.0,
                 beta: float = 2.0, theta: float = 2.0, truncation: int = 4,
                 region_nodes: int | Sequence[int] = 11, c_max: float = 100.0,
                 ts: float = 1e-3) -> None:
        if order not in (2, 3):
            raise ValueError(f"order must be 2 or 3, got {order}")
        check_range("lam", lam, 0.0, math.inf, low_open=True)
        check_range("psi", psi, 0.0, math.inf, low_open=True)
        check_range("h_min", h_min, 0.0, math.inf, low_open=True)
        check_range("h_max", h_max, h_min, math.inf)
        check_range("h_hat0", h_hat0, h_min, h_max)
        check_range("ts", ts, 0.0, math.inf, low_open=True)
        n = int(order)
        self._controller = np.zeros(1, CONTROLLER)
        self._parameters, self._state = self._controller["parameters"], self._controller["state"]
        self._fields = field_views(self._parameters)
        self._controller_words = kernel_argument(self._controller)
        self.k_d, self.k_a, self.k_sl, self.phi, self.gamma = k_d, k_a, k_sl, phi, gamma
        self.lam, self.h_hat0 = float(lam), float(h_hat0)
        self.lattice = GaussianLattice(n, beta, theta, truncation, region_nodes, None, c_max)
        par = self._parameters[0]
        par["order"], par["ts"], par["psi"] = n, float(ts), float(psi)
        par["h_min"], par["h_max"] = float(h_min), float(h_max)
        # Λ = binomial coefficients of (p + λ)^(n−1), highest power of λ first (step 2);
        # λ_v = [0, Λ_0 … Λ_{n−2}] follows as a_r^(n) is the derivative of a_r^(n−1) (6.8, 6.11).
        par["Lambda"][:n] = [math.comb(n - 1, j) * self.lam ** (n - 1 - j) for j in range(n)]
        # p = ∞ weights (6.21) so that {r <= 1 + Ψ} is the lattice's box A (see above).
        par["w_inv"][:n] = [(1.0 + self.psi) / (mi * self.lattice.delta) if mi > 0 else math.inf
                            for mi in self.lattice.region_nodes]
        self.reset()

    # -- Controller interface -------------------------------------------------------------
    def reset(self) -> None:
        """Back to k = 0: ĉ = 0, ĥ = ĥ(0), empty difference histories, w = 0."""
        self.lattice.reset()
        self._state.fill(0)
        self._state["h_hat"] = self.h_hat0

    def hold_reference(self, x_d: float) -> None:
        """Restart the difference history of x_d at the constant ``x_d``: from the next step on
        its derivatives are 0, without the impulse x_d^(n) ≈ −ẋ_d/t_s^(n−1) that holding a
        moving reference would put into a_r (the safe state's hold: from 3.8 rad/s, a one-step
        w of 3e3 on example 7.1)."""
        self._state["x_d_past"] = float(x_d)

    def step(self, x_d: float, y: float, adapt: bool = True) -> float:
        """One step of section 6.4: return w(k) and, if ``adapt``, adapt ĉ, ĥ for step k + 1."""
        return _gnnc_step(self._controller_words, self.lattice.geometry_words,
                          self.lattice.weights, float(x_d), float(y), bool(adapt))

    @property
    def design_region(self) -> tuple[float, ...]:
        """Half-widths m_iΔ/(1 + Ψ) of A_d = {r <= 1} per state axis (y, ẏ, ÿ): where the
        network acts alone (m = 0) — the region a reference must stay in
        (:func:`~hysteresis_control.core.safety.region_violations`)."""
        return tuple(1.0 / w for w in self._parameters["w_inv"][0, :self.order].tolist())

    @property
    def s(self) -> float:
        """Sliding surface s(k) of the last step (step 2)."""
        return self._state["s"].item()

    @property
    def m(self) -> float:
        """Modulation m(k) of the last step (6.19)."""
        return self._state["m"].item()

    @property
    def h_hat(self) -> float:
        """Current estimate ĥ of the inverse input gain h = 1/b."""
        return self._state["h_hat"].item()

    def diagnostics(self) -> dict[str, float]:
        """Internals of the last step: w, s, s_Δ, r, m, u_pd, u_ad, u_sl, a_r^(n), ĥ."""
        return dict(zip(DIAGNOSTICS, self._state[list(DIAGNOSTICS)].item()))

    def state_dict(self) -> dict[str, np.ndarray]:
        """The learned parameters: ĉ (shape (N,)) and ĥ (shape ())."""
        return {"c_hat": self.lattice.weights.copy(), "h_hat": np.array(self.h_hat)}

    def load_state_dict(self, state: dict[str, np.ndarray]) -> None:
        """Restore ĉ and ĥ from :meth:`state_dict`; wrong keys, shapes or values raise
        ValueError."""
        missing = {"c_hat", "h_hat"} - set(state)
        if missing:
            raise ValueError(f"state dict lacks {sorted(missing)}")
        c = np.asarray(state["c_hat"], dtype=float)
        h = np.asarray(state["h_hat"], dtype=float)
        if c.shape != (self.lattice.size,):
            raise ValueError(f"c_hat must have shape ({self.lattice.size},), got {c.shape}")
        if h.shape != ():
            raise ValueError(f"h_hat must be a scalar array, got shape {h.shape}")
        if not (np.all(np.isfinite(c)) and self.h_min <= float(h) <= self.h_max):
            raise ValueError(f"c_hat must be finite and h_hat in [{self.h_min}, {self.h_max}], "
                             f"got h_hat = {float(h)}")
        self.lattice.weights[:] = np.clip(c, -self.lattice.c_max, self.lattice.c_max)
        self._state["h_hat"] = float(h)
