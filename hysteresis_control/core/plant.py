"""Linear plants driven by the actuator output v (chapter 7).

A plant is a strictly causal discrete transfer function in z⁻¹: ``step(v(k))``
returns y(k+1), so the loop of section 6.4 (controller at k, plant output at k+1)
never needs an algebraic loop.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

__all__ = ["DiscreteTransferFunction", "EXAMPLE_PLANTS"]


@njit(cache=True)
def _difference_equation(buf, nb, na, nv, v):
    """y(k+1) of the class's difference equation; shifts v(k) and y(k+1) into the histories.

    ``buf`` = [b_0 … b_m, a_1 … a_n, v(k) … v(k−nv+1), y(k) … y(k−n+1)]: one array, because
    each array argument of a numba call costs as much as this whole sum.
    """
    vo = nb + na
    yo = vo + nv
    for i in range(nv - 1, 0, -1):
        buf[vo + i] = buf[vo + i - 1]
    buf[vo] = v
    vd = vo + nv - nb          # v(k+1-d-j) sits at vd + j
    acc = 0.0
    for j in range(nb):
        acc += buf[j] * buf[vd + j]
    for i in range(na):
        acc -= buf[nb + i] * buf[yo + i]
    for i in range(na - 1, 0, -1):
        buf[yo + i] = buf[yo + i - 1]
    if na:
        buf[yo] = acc
    return acc


class DiscreteTransferFunction:
    r"""y = G(z⁻¹) v with G = gain · z^{-d} · B(z⁻¹)/A(z⁻¹).

    .. math::

        y(k) = -\sum_{i=1}^{n} a_i\,y(k-i) + g \sum_{j=0}^{m} b_j\,v(k-d-j)

    Parameters
    ----------
    numerator : sequence of float
        b_0 … b_m, coefficients of B in powers of z⁻¹.
    denominator : sequence of float
        1, a_1 … a_n, coefficients of A in powers of z⁻¹ (normalised so a_0 = 1).
    delay : int
        d >= 1 samples of pure delay (the z⁻¹ in front of the thesis's plants).
    gain : float
        g, e.g. 1e-7 for the plant of examples 7.1–7.2.
    y0 : float
        Initial output history y(k) = y0 for k <= 0 (past inputs are zero).
    """

    def __init__(self, numerator: Sequence[float], denominator: Sequence[float],
                 delay: int = 1, gain: float = 1.0, y0: float = 0.0) -> None:
        den = np.asarray(denominator, dtype=float)
        num = np.asarray(numerator, dtype=float)
        if den.ndim != 1 or den.size < 1 or den[0] == 0.0:
            raise ValueError("denominator needs a nonzero leading coefficient")
        if delay < 1:
            raise ValueError(f"the plant must be strictly causal (delay >= 1), got {delay}")
        # Strip leading zero numerator terms into the delay, as cont2discrete produces them.
        nz = int(np.argmax(num != 0.0)) if np.any(num != 0.0) else 0
        self.delay = int(delay) + nz
        self.b = tuple(float(x) * gain / den[0] for x in num[nz:])
        self.a = tuple(float(x) / den[0] for x in den[1:])
        self.y0 = float(y0)
        self.reset()

    @classmethod
    def from_continuous(cls, numerator: Sequence[float], denominator: Sequence[float],
                        ts: float, y0: float = 0.0) -> DiscreteTransferFunction:
        """Zero-order-hold discretisation of num(s)/den(s) at sample time ``ts`` (scipy)."""
        from scipy.signal import cont2discrete

        num_d, den_d, _ = cont2discrete((np.atleast_1d(numerator), np.atleast_1d(denominator)),
                                        ts, method="zoh")
        num_d = np.atleast_1d(np.squeeze(num_d))
        # Drop numerical dust in the leading (structurally zero) coefficient of a
        # strictly proper G(s) so it becomes the one-sample delay.
        scale = max(np.max(np.abs(num_d)), 1e-300)
        num_d = np.where(np.abs(num_d) < 1e-12 * scale, 0.0, num_d)
        if num_d[0] != 0.0:
            raise ValueError("continuous plant must be strictly proper for a causal ZOH model")
        return cls(num_d[1:], den_d, delay=1, gain=1.0, y0=y0)

    @property
    def order(self) -> int:
        """n, the order of A (the plant order of chapter 6)."""
        return len(self.a)

    def reset(self) -> None:
        nb, na = len(self.b), len(self.a)
        self._sizes = (nb, na, self.delay - 1 + nb)
        # coefficients, then v(k-i) (zero: no past input), then y(k-i) = y0
        self._buf = np.concatenate((self.b, self.a, np.zeros(self._sizes[2]), np.full(na, self.y0)))
        self.output = self.y0

    def step(self, v: float) -> float:
        """Apply v(k); return y(k+1) = Σ b_j v(k+1−d−j) − Σ a_i y(k+1−i), summed in this order."""
        nb, na, nv = self._sizes
        self.output = y = _difference_equation(self._buf, nb, na, nv, float(v))
        return y


#: The plants of chapter 7 as (numerator, denominator, delay, gain).
EXAMPLE_PLANTS = {
    "second_order": ((5.4735, 5.464), (1.0, -1.9948, 0.99478), 1, 1e-7),
    "third_order": ((0.0333, 0.1330, 0.0332), (1.0, -2.9950, 2.9900, -0.9950), 1, 1e-8),
}
