r"""Recursive least squares of the Duhem model's parameters (α, c, B1) from measured moves.

(4.2) is linear in p = (αc, α, B1) when written for one measured move
Δu = u(k) − u(k−1), Δv = v(k) − v(k−1):

.. math::

    \Delta v = p_1\,|\Delta u|\,u(k-1) - p_2\,|\Delta u|\,v(k-1) + p_3\,\Delta u
             = \varphi^T p,\qquad
    \varphi = \bigl(|\Delta u|\,u(k-1),\ -|\Delta u|\,v(k-1),\ \Delta u\bigr),

so p is estimated on line by RLS with forgetting; α̂ = p2, ĉ = p1/p2, B̂1 = p3. This is
a parametric identification of the Duhem class: it needs no network, and it is what the
``duhem_rls`` rule of :class:`~hysteresis_control.core.drnn_compensator.DRNNCompensator`
inverts (not the thesis's model-free DRNN of chapter 5).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["DuhemParameterRLS", "rls_update", "duhem_parameters"]


@njit(cache=True)
def rls_update(p, P, du, u_prev, v_prev, dv, lam, du_ref, du_min, p_cov):
    r"""One RLS step (in place) on Δv = φᵀp; False if the sample was skipped.

    With φ divided by ``du_ref`` (so P stays well scaled):

    .. math::

        k = \frac{P\varphi}{\lambda + \varphi^T P\varphi},\quad
        p \leftarrow p + k\,(\Delta v/du_{ref} - \varphi^T p),\quad
        P \leftarrow \mathrm{sym}\bigl((P - k\,(P\varphi)^T)/\lambda\bigr)

    and P scaled down to trace 3·p_cov when it grows beyond (wind-up under poor excitation).
    Moves with |Δu| < du_min carry no information and are skipped. Written out for the three
    parameters: numpy's 3-vector algebra (a dozen temporaries and three BLAS calls) costs
    more than the rest of the compensator's step.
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
            P[i, j] = P[j, i] = 0.5 * ((P[i, j] - k[i] * g[j]) / lam
                                       + (P[j, i] - k[j] * g[i]) / lam)
    tr = P[0, 0] + P[1, 1] + P[2, 2]
    if tr > 3.0 * p_cov:
        scale = 3.0 * p_cov / tr
        for i in range(3):
            for j in range(3):
                P[i, j] *= scale
    return True


@njit(cache=True)
def duhem_parameters(p):
    """(α̂, ĉ, B̂1) from p = (αc, α, B1): α̂ clipped at 0, ĉ = p1/p2 (0 while α̂ ≈ 0)."""
    alpha = max(0.0, p[1])
    c = p[0] / p[1] if p[1] > 1e-6 else 0.0
    return alpha, c, p[2]


class DuhemParameterRLS:
    """RLS estimate of p = (αc, α, B1) of (4.2) (module docstring).

    Parameters
    ----------
    p0 : tuple of 3 floats
        Initial estimate (default: no memory, unit slope).
    p_cov : float
        Initial covariance P = p_cov·I, and the bound on trace P / 3.
    lam : float
        Forgetting factor λ in (0, 1].
    du_ref : float
        Scale of the regressor, command units.
    du_min : float
        Smallest |Δu| learned from.
    """

    def __init__(self, p0=(0.0, 0.0, 1.0), p_cov: float = 1e3, lam: float = 0.9995,
                 du_ref: float = 1e-3, du_min: float = 1e-9) -> None:
        self.p0 = np.array(p0, dtype=float)
        self.p_cov, self.lam = float(p_cov), float(lam)
        self.du_ref, self.du_min = float(du_ref), float(du_min)
        self.reset()

    def reset(self) -> None:
        """The initial estimate and covariance; no sample learned."""
        self.p = self.p0.copy()
        self.P = np.eye(3) * self.p_cov
        self.n = 0

    def update(self, du: float, u_prev: float, v_prev: float, dv: float) -> None:
        """Learn one measured move: Δu from u(k−1), Δv from v(k−1)."""
        if rls_update(self.p, self.P, du, u_prev, v_prev, dv, self.lam, self.du_ref,
                      self.du_min, self.p_cov):
            self.n += 1

    def params(self) -> tuple[float, float, float]:
        """(α̂, ĉ, B̂1) of :func:`duhem_parameters`."""
        return duhem_parameters(self.p)
