"""Gaussian network controller (GNNC) of chapter 6, discrete form of section 6.4.

Two objects, one job each:

* :class:`GaussianLattice` — the radial Gaussian network f_A(x) = Σ ĉ_i g(x − ξ_i) on a
  regular mesh (6.22–6.23), sized by the rules of sections 6.2–6.3 (6.28–6.31), with the
  truncated evaluation and the weight update (6.32) in one numba kernel.
* :class:`GaussianNetworkController` — the 12-step procedure of section 6.4: error state,
  sliding surface s, dead-zone error s_Δ, modulation m, the sliding, adaptive and
  feedback components and their blend w (6.15), then the adaptation of ĉ (6.32) and ĥ
  (step 11).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numba
import numpy as np

__all__ = ["GaussianLattice", "GaussianNetworkController"]

#: The lattice kernel pads to this many axes (size-1 axes carry the factor 1), so one
#: compiled kernel serves plant orders 1–3; a 4-D lattice would already need 31⁴ ≈ 9·10⁵ nodes.
_MAX_DIM = 3


# Geometry vector of a lattice, shared by Python and the kernels: node counts, lowest
# node and mesh step per (padded) axis, then the exponent a = πσ_v², radius l, c_max.
_G_COUNTS, _G_LOWS, _G_DELTA, _G_A, _G_RADIUS, _G_CMAX, _G_SIZE = 0, 3, 6, 9, 10, 11, 12


@numba.njit(cache=True, nogil=True)
def _evaluate_and_adapt(weights, geo, x0, x1, x2, scale):
    """u_ad = Σ ĉ_i g(x − ξ_i) over the nodes within l mesh steps (∞-norm) of x, then
    ĉ_i += scale·g_i.

    The Gaussian (6.23) is separable, exp(−a d²) = Π_j exp(−a (x_j − ξ_j)²), so the
    per-axis factors are computed once (2l exponentials per axis) and the box of
    (2l)^n nodes is visited as products. u_ad uses the weights before the update, as
    step 6 precedes step 10 in section 6.4. Padding axes have one node, step 0, factor 1.
    """
    a, radius, c_max = geo[_G_A], geo[_G_RADIUS], geo[_G_CMAX]
    width = int(2.0 * radius) + 2
    fac = np.ones((3, width))
    first = np.zeros(3, dtype=np.int64)
    nsel = np.ones(3, dtype=np.int64)
    counts = np.empty(3, dtype=np.int64)
    for j in range(3):
        counts[j] = int(geo[_G_COUNTS + j])
        delta = geo[_G_DELTA + j]
        if delta == 0.0:
            continue
        xj = x0 if j == 0 else (x1 if j == 1 else x2)
        low = geo[_G_LOWS + j]
        pos = (xj - low) / delta
        lo = max(0, int(math.ceil(pos - radius)))
        hi = min(counts[j] - 1, int(math.floor(pos + radius)))
        if hi < lo:
            return 0.0  # x is farther than the truncation radius from every node
        first[j] = lo
        nsel[j] = hi - lo + 1
        for i in range(nsel[j]):
            d = xj - (low + (lo + i) * delta)
            fac[j, i] = math.exp(-a * d * d)
    u_ad = 0.0
    s1 = counts[1] * counts[2]
    s2 = counts[2]
    for i0 in range(nsel[0]):
        g0 = fac[0, i0]
        b0 = (first[0] + i0) * s1
        for i1 in range(nsel[1]):
            g01 = g0 * fac[1, i1]
            b1 = b0 + (first[1] + i1) * s2
            for i2 in range(nsel[2]):
                g = g01 * fac[2, i2]
                idx = b1 + first[2] + i2
                c = weights[idx]
                u_ad += c * g
                if scale != 0.0:
                    c += scale * g
                    # Projection onto the box |ĉ_i| <= c_max keeps the weights bounded.
                    weights[idx] = c_max if c > c_max else (-c_max if c < -c_max else c)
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
    are evaluated (the ∞-norm of (6.31); (2l)^n nodes instead of N). The neglected tail
    is bounded by :meth:`truncation_bound`.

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
    """

    def __init__(self, dimension: int = 2, beta: float = 2.0, theta: float = 2.0,
                 truncation: int = 4, region_nodes: int | Sequence[int] = 11,
                 center: Sequence[float] | None = None, c_max: float = 100.0) -> None:
        if not 1 <= int(dimension) <= _MAX_DIM or int(dimension) != dimension:
            raise ValueError(f"dimension must be an integer in [1, {_MAX_DIM}], got {dimension}")
        n = int(dimension)
        _check_range("beta", beta, 0.0, math.inf, low_open=True)
        _check_range("theta", theta, 1.0, math.inf)
        _check_range("c_max", c_max, 0.0, math.inf, low_open=True)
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
        self._a = math.pi * self.sigma_v2  # exponent coefficient of (6.23)
        pad = _MAX_DIM - n
        lows = [c - (mi + self.truncation) * self.delta for c, mi in zip(center, self.region_nodes)]
        self._lows = np.array(lows)
        self.geometry = np.array(list(self.shape) + [1] * pad + lows + [0.0] * pad
                                 + [self.delta] * n + [0.0] * pad
                                 + [self._a, float(self.truncation), self.c_max], dtype=float)
        assert self.geometry.size == _G_SIZE
        self.weights = np.zeros(self.size)

    def nodes(self) -> np.ndarray:
        """All centres ξ_i, shape (N, n), in the order of :attr:`weights` (C order)."""
        axes = [self._lows[j] + self.delta * np.arange(self.shape[j])
                for j in range(self.dimension)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, self.dimension)

    def gaussian(self, x: np.ndarray) -> np.ndarray:
        """g(x − ξ_i) of (6.23) for every node, untruncated, shape (N,) (for inspection)."""
        d2 = np.sum((self.nodes() - np.asarray(x, dtype=float)) ** 2, axis=-1)
        return np.exp(-math.pi * self.sigma_v2 * d2)

    def evaluate(self, x: Sequence[float], scale: float = 0.0) -> float:
        """Truncated f_A(x) (6.22) with the current weights, then ĉ_i += scale·g(x − ξ_i) (6.32).

        Pass ``scale = −ts·k_a·(1 − m)·s_Δ`` for the update of section 6.4 step 10; the
        returned value uses the weights from before the update.
        """
        x0, x1, x2 = (list(map(float, x)) + [0.0] * _MAX_DIM)[:_MAX_DIM]
        return _evaluate_and_adapt(self.weights, self.geometry, x0, x1, x2, float(scale))

    def truncation_bound(self) -> float:
        r"""Upper bound on :math:`\sum_{\text{excluded } i} g(\mathbf x-\xi_i)` for any x.

        With :math:`a = \pi\sigma_v^2` and ρ = lΔ, the 1-D tail beyond ρ is at most
        :math:`T = 2e^{-a\rho^2}/(1-e^{-2a\rho\Delta})` (geometric majorant) and a full 1-D
        row sums to at most :math:`S = 1 + \sqrt{\pi/a}/\Delta` (unimodal sum vs. integral).
        A node is excluded when one coordinate is farther than ρ, so the union bound gives
        :math:`n\,T\,S^{n-1}`. Times max|ĉ_i| it bounds the truncation error ε₃ of (6.27).
        """
        a, rho, d, n = self._a, self.truncation * self.delta, self.delta, self.dimension
        tail = 2.0 * math.exp(-a * rho * rho) / (1.0 - math.exp(-2.0 * a * rho * d))
        row = 1.0 + math.sqrt(math.pi / a) / d
        return n * tail * row ** (n - 1)

    def reset(self) -> None:
        """ĉ(0) = 0: no prior knowledge of the plant's nonlinearity."""
        self.weights[:] = 0.0


# Parameter and state vectors of the controller kernel (one compiled call per step).
_P_ORDER, _P_TS, _P_KD, _P_KA, _P_KSL, _P_PHI, _P_GAMMA, _P_PSI = range(8)
_P_HMIN, _P_HMAX, _P_LAMBDA, _P_WINV, _P_SIZE = 8, 9, 10, 13, 16
_STATE_NAMES = ("w", "s", "s_delta", "r", "m", "u_pd", "u_ad", "u_sl", "a_r", "h_hat")
(_S_W, _S_S, _S_SDELTA, _S_R, _S_M, _S_UPD, _S_UAD, _S_USL, _S_AR, _S_HHAT) = range(10)
_S_SEEN, _S_YHIST, _S_DHIST, _S_SIZE = 10, 11, 14, 18  # y(k..k−2), x_d(k..k−3)


@numba.njit(cache=True, nogil=True)
def _gnnc_step(p, geo, st, weights, x_d, y, adapt):
    """Steps 1–11 of section 6.4 on the state vector ``st``; returns w(k) (see the class).
    Without ``adapt``, steps 10 and 11 are skipped: ĉ and ĥ stay as they are."""
    if not (math.isfinite(x_d) and math.isfinite(y)):
        return st[_S_W]
    n = int(p[_P_ORDER])
    ts = p[_P_TS]
    for i in range(n - 1, 0, -1):
        st[_S_YHIST + i] = st[_S_YHIST + i - 1]
    for i in range(n, 0, -1):
        st[_S_DHIST + i] = st[_S_DHIST + i - 1]
    st[_S_YHIST] = y
    st[_S_DHIST] = x_d
    # Step 1: backward differences, order j only once j + 1 samples have been seen.
    seen = min(st[_S_SEEN] + 1.0, n + 1.0)
    st[_S_SEEN] = seen
    inv = 1.0 / ts
    y0, y1, y2 = st[_S_YHIST], st[_S_YHIST + 1], st[_S_YHIST + 2]
    d0, d1, d2, d3 = st[_S_DHIST], st[_S_DHIST + 1], st[_S_DHIST + 2], st[_S_DHIST + 3]
    x1 = (y0 - y1) * inv if seen > 1.0 else 0.0
    xd1 = (d0 - d1) * inv if seen > 1.0 else 0.0
    x2 = (y0 - 2.0 * y1 + y2) * inv * inv if (n == 3 and seen > 2.0) else 0.0
    xd2 = (d0 - 2.0 * d1 + d2) * inv * inv if seen > 2.0 else 0.0
    if n == 2:
        xd_n = xd2
        xd2 = 0.0  # not a state component for n = 2
    else:
        xd_n = (d0 - 3.0 * d1 + 3.0 * d2 - d3) * inv * inv * inv if seen > 3.0 else 0.0
    e0, e1, e2 = y0 - d0, x1 - xd1, x2 - xd2
    lam0, lam1, lam2 = p[_P_LAMBDA], p[_P_LAMBDA + 1], p[_P_LAMBDA + 2]
    s = lam0 * e0 + lam1 * e1 + lam2 * e2                  # step 2, Λᵀx̃ (Λ zero-padded)
    a_r = (lam0 * e1 + lam1 * e2 if n == 3 else lam0 * e1) - xd_n  # step 7, λ_vᵀx̃ − x_d^(n)
    r = max(abs(y0) * p[_P_WINV], abs(x1) * p[_P_WINV + 1], abs(x2) * p[_P_WINV + 2])  # (6.21)
    phi = p[_P_PHI]
    q = s / phi
    sat_s = 1.0 if q > 1.0 else (-1.0 if q < -1.0 else q)
    s_delta = s - phi * sat_s                              # step 3 (6.25)
    m = min(1.0, max(0.0, (r - 1.0) / p[_P_PSI]))          # step 4 (6.19)
    u_sl = -p[_P_KSL] * sat_s                              # step 5 (6.18)
    scale = -ts * p[_P_KA] * (1.0 - m) * s_delta if adapt else 0.0  # step 10 (6.32), after u_ad
    u_ad = _evaluate_and_adapt(weights, geo, y0, x1, x2, scale)  # step 6 (6.22)
    h_hat = st[_S_HHAT]
    u_pd = -p[_P_KD] * s - h_hat * a_r                     # step 7 (6.16)
    w = u_pd + (1.0 - m) * u_ad + m * u_sl                 # step 8 (6.15)
    # Step 11 (sign and s_Δ: see the class docstring); projection keeps sgn(ĥ) > 0.
    if adapt:
        h_hat += ts * p[_P_GAMMA] * s_delta * a_r
        st[_S_HHAT] = min(p[_P_HMAX], max(p[_P_HMIN], h_hat))
    st[_S_W], st[_S_S], st[_S_SDELTA], st[_S_R], st[_S_M] = w, s, s_delta, r, m
    st[_S_UPD], st[_S_UAD], st[_S_USL], st[_S_AR] = u_pd, u_ad, u_sl, a_r
    return w


def _packed(index: int, name: str, low: float, low_open: bool, doc: str) -> property:
    """A gain stored in the kernel's parameter vector ``_p``, validated when set."""
    def get(self) -> float:
        return self._p.item(index)

    def set(self, value: float) -> None:
        _check_range(name, value, low, math.inf, low_open=low_open)
        self._p[index] = float(value)

    return property(get, set, doc=doc)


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
    """

    def __init__(self, order: int = 2, k_d: float = 100.0, k_a: float = 50.0, k_sl: float = 10.0,
                 phi: float = 0.005, lam: float = 10.0, gamma: float = 1.0, psi: float = 0.2,
                 h_hat0: float = 1.0, h_min: float = 0.01, h_max: float = 100.0,
                 beta: float = 2.0, theta: float = 2.0, truncation: int = 4,
                 region_nodes: int | Sequence[int] = 11, c_max: float = 100.0,
                 ts: float = 1e-3) -> None:
        if order not in (2, 3):
            raise ValueError(f"order must be 2 or 3, got {order}")
        _check_range("k_d", k_d, 0.0, math.inf, low_open=True)
        _check_range("k_a", k_a, 0.0, math.inf)
        _check_range("k_sl", k_sl, 0.0, math.inf)
        _check_range("phi", phi, 0.0, math.inf, low_open=True)
        _check_range("lam", lam, 0.0, math.inf, low_open=True)
        _check_range("gamma", gamma, 0.0, math.inf)
        _check_range("psi", psi, 0.0, math.inf, low_open=True)
        _check_range("h_min", h_min, 0.0, math.inf, low_open=True)
        _check_range("h_max", h_max, h_min, math.inf)
        _check_range("h_hat0", h_hat0, h_min, h_max)
        _check_range("ts", ts, 0.0, math.inf, low_open=True)
        self.order = n = int(order)
        self.lam, self.psi = float(lam), float(psi)
        self.h_hat0, self.h_min, self.h_max = float(h_hat0), float(h_min), float(h_max)
        self.ts = float(ts)
        self.lattice = GaussianLattice(n, beta, theta, truncation, region_nodes, None, c_max)
        # Λ = binomial coefficients of (p + λ)^(n−1), highest power of λ first (step 2);
        # λ_v = [0, Λ_0 … Λ_{n−2}] follows as a_r^(n) is the derivative of a_r^(n−1) (6.8, 6.11).
        Lambda = [math.comb(n - 1, j) * self.lam ** (n - 1 - j) for j in range(n)]
        # p = ∞ weights (6.21) so that {r <= 1 + Ψ} is the lattice's box A (see above).
        w_inv = [(1.0 + self.psi) / (mi * self.lattice.delta) if mi > 0 else math.inf
                 for mi in self.lattice.region_nodes]
        pad = [0.0] * (3 - n)
        self._p = np.array([n, self.ts, float(k_d), float(k_a), float(k_sl), float(phi),
                            float(gamma),
                            self.psi, self.h_min, self.h_max] + Lambda + pad + w_inv + pad)
        assert self._p.size == _P_SIZE
        self._st = np.zeros(_S_SIZE)
        self.reset()

    # Gains read by the kernel from the packed parameter vector; setting one (a live ROS
    # parameter) takes effect on the next step.
    k_d = _packed(2, "k_d", 0.0, True, "feedback gain k_d of (6.16)")
    k_a = _packed(3, "k_a", 0.0, False, "adaptation rate k_a of (6.32)")
    k_sl = _packed(4, "k_sl", 0.0, False, "sliding gain k_sl of (6.18)")
    phi = _packed(5, "phi", 0.0, True, "boundary layer Φ of (6.18), (6.25)")
    gamma = _packed(6, "gamma", 0.0, False, "adaptation rate γ of ĥ (6.17)")

    # -- Controller interface -------------------------------------------------------------
    def reset(self) -> None:
        """Back to k = 0: ĉ = 0, ĥ = ĥ(0), empty difference histories, w = 0."""
        self.lattice.reset()
        self._st[:] = 0.0
        self._st[_S_HHAT] = self.h_hat0

    def hold_reference(self, x_d: float) -> None:
        """Restart the difference history of x_d at the constant ``x_d``: from the next step on
        its derivatives are 0, without the impulse x_d^(n) ≈ −ẋ_d/t_s^(n−1) that holding a
        moving reference would put into a_r (the safe state's hold: from 3.8 rad/s, a one-step
        w of 3e3 on example 7.1)."""
        self._st[_S_DHIST:_S_DHIST + 4] = float(x_d)

    def step(self, x_d: float, y: float, adapt: bool = True) -> float:
        """One step of section 6.4: return w(k) and, if ``adapt``, adapt ĉ, ĥ for step k + 1."""
        return _gnnc_step(self._p, self.lattice.geometry, self._st, self.lattice.weights,
                          float(x_d), float(y), bool(adapt))

    @property
    def design_region(self) -> tuple[float, ...]:
        """Half-widths m_iΔ/(1 + Ψ) of A_d = {r <= 1} per state axis (y, ẏ, ÿ): where the
        network acts alone (m = 0) — the region a reference must stay in
        (:func:`~hysteresis_control.core.safety.region_violations`)."""
        return tuple(1.0 / w for w in self._p[_P_WINV:_P_WINV + self.order].tolist())

    @property
    def s(self) -> float:
        """Sliding surface s(k) of the last step (step 2)."""
        return self._st.item(_S_S)

    @property
    def m(self) -> float:
        """Modulation m(k) of the last step (6.19)."""
        return self._st.item(_S_M)

    @property
    def h_hat(self) -> float:
        """Current estimate ĥ of the inverse input gain h = 1/b."""
        return self._st.item(_S_HHAT)

    def diagnostics(self) -> dict[str, float]:
        """Internals of the last step: w, s, s_Δ, r, m, u_pd, u_ad, u_sl, a_r^(n), ĥ."""
        return dict(zip(_STATE_NAMES, self._st[:len(_STATE_NAMES)].tolist()))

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
        self._st[_S_HHAT] = float(h)


def _check_range(name: str, value: float, low: float, high: float, low_open: bool = False) -> None:
    """Raise ValueError naming the parameter unless value is finite-or-inf within the range."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and not math.isnan(value)
    ok = ok and (value > low if low_open else value >= low) and value <= high
    if not ok:
        lb = "(" if low_open else "["
        raise ValueError(f"{name} = {value!r} is outside {lb}{low}, {high}]")
