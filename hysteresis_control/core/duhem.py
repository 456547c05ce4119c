r"""The modified Duhem (Coleman–Hodgdon) model (4.1)/(4.2) and its one-step inverse.

The model, its one-sided slopes and the solution of (4.2) for the command are here, once;
the actuator (:class:`~hysteresis_control.core.hysteresis.DuhemHysteresis`), the exact
inverse (:class:`~hysteresis_control.core.inverse.DuhemInverse`) and the Duhem-parametric
compensator rule (:mod:`~hysteresis_control.core.drnn_compensator`) use them.

The discrete model (4.2), forward difference of :math:`\dot v = \alpha|\dot u|(cu-v) + B_1\dot u`
(4.1), with the memory variable z = c u(k−1) − v(k−1):

.. math::

    v(k) = v(k-1) + \alpha\,|\Delta u|\,z + B_1\,\Delta u,\qquad \Delta u = u(k) - u(k-1).

Solving (4.2) for Δu
--------------------
With d = w(k) − v(k−1), a move of sign s gives Δv = (α s z + B1) Δu (:func:`one_sided_slope`),
so each direction has one candidate Δu_s = d / (α s z + B1), valid when sgn(Δu_s) = s. Hence
0, 1 or 2 solutions:

* |α z| < B1: exactly one (the *natural* direction s = sgn d);
* α z sgn(d) > B1: two — the natural one and a *reversal* one (u moves against d while v
  still moves with it, and |z| shrinks);
* α z sgn(d) < −B1: none — v cannot move towards w this step (*infeasible*).

Branch choice at turning points: after a long up-branch, z ≫ B1/α and v cannot fall until z
has been brought down to B1/α; doing so on the reversal branch raises v by R(ζ)
(:func:`reversal_rise`). The inverse takes the reversal branch — reverses u early while w
still rises — as soon as the predicted remaining travel of w before its turning point is at
most (1 + safety) R(ζ) + margin; z then reaches B1/α when w peaks and v follows w over the
top without overshoot. Once on the reversal branch the choice is latched until that branch
is no longer available or d changes sign (no chattering). Reversing too early costs nothing
(v still equals w; z merely reaches B1/α early and the natural branch resumes).

No solution: u moves towards w by the step that brings |z| back to the feasible boundary
(B1 − 2 slope_min)/α, at most ``du_recover`` — the only way to regain control.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["BRANCHES", "HOLD", "NATURAL", "REVERSAL", "INFEASIBLE", "duhem_output",
           "one_sided_slope", "reversal_rise", "solve_step", "duhem_branch_step"]

BRANCHES = ("hold", "natural", "reversal", "infeasible")
"""Names of the moves of :func:`solve_step`, by its branch code."""
HOLD, NATURAL, REVERSAL, INFEASIBLE = range(4)


@njit(cache=True)
def duhem_output(u: float, u_prev: float, v_prev: float, alpha: float, c: float,
                 b1: float) -> float:
    """v(k) of (4.2) for the command u(k) from the state (u(k−1), v(k−1))."""
    du = u - u_prev
    return v_prev + alpha * abs(du) * (c * u_prev - v_prev) + b1 * du


@njit(cache=True)
def one_sided_slope(z: float, direction: float, alpha: float, b1: float) -> float:
    """Δv/Δu of (4.2) for a move of sign ``direction``: α sgn(Δu) z + B1.

    The two sides differ, and right after a reversal the slope of the new direction can be
    negative (z sgn(Δu) < −B1/α).
    """
    return alpha * direction * z + b1


@njit(cache=True)
def reversal_rise(zeta: float, alpha: float, c: float, b1: float) -> float:
    r"""Rise of v on the reversal branch while ζ = s·z falls from ``zeta`` to B1/α.

    .. math::

        R(\zeta) = (\zeta - B_1/\alpha) - \frac{c}{\alpha}
                   \ln\frac{\alpha\zeta + c - B_1}{c},

    the integral of dv/dζ = (αζ − B1)/(αζ + c − B1) along that branch of (4.1); 0 where
    ζ <= B1/α or the model has no memory (α or c not positive).
    """
    if alpha <= 0.0 or c <= 0.0:
        return 0.0
    z0 = b1 / alpha
    if zeta <= z0:
        return 0.0
    arg = (alpha * zeta + c - b1) / c
    return (zeta - z0) - (c / alpha) * math.log(arg) if arg > 0.0 else 0.0


@njit(cache=True)
def solve_step(d, z, alpha, c, b1, travel, latched, anticipate, safety, margin, slope_min,
               du_recover):
    """Δu that moves v(k−1) by d under (4.2), with the branch choice of the module docstring.

    Parameters
    ----------
    d : float
        w(k) − v(k−1).
    z : float
        c u(k−1) − v(k−1).
    alpha, c, b1 : float
        The model's parameters.
    travel : float
        Predicted remaining travel of w before it turns (see
        :func:`~hysteresis_control.core.compensator.predicted_travel`).
    latched : bool
        On the reversal branch since an earlier step.
    anticipate, safety, margin : bool, float, float
        Take the reversal branch once travel <= (1 + safety) R(ζ) + margin.
    slope_min : float
        A branch whose |slope| is below this is unavailable.
    du_recover : float
        Largest |Δu| of the infeasible case's recovery move.

    Returns
    -------
    du : float
    branch : int
        Index into :data:`BRANCHES`.
    latched : bool
    slope : float
        Δv/Δu of the chosen move (the one-sided sensitivity y_s).
    """
    if d == 0.0 or not math.isfinite(d):
        return 0.0, HOLD, latched, b1
    s = 1.0 if d > 0.0 else -1.0
    slope_nat = one_sided_slope(z, s, alpha, b1)
    slope_rev = one_sided_slope(z, -s, alpha, b1)
    nat_ok = slope_nat >= slope_min
    rev_ok = slope_rev <= -slope_min
    if nat_ok and rev_ok:
        take_rev = latched
        if not take_rev and anticipate:
            take_rev = travel <= (1.0 + safety) * reversal_rise(s * z, alpha, c, b1) + margin
        if take_rev:
            return d / slope_rev, REVERSAL, True, slope_rev
        return d / slope_nat, NATURAL, False, slope_nat
    if nat_ok:
        return d / slope_nat, NATURAL, False, slope_nat
    if rev_ok:
        return d / slope_rev, REVERSAL, latched, slope_rev
    target = (b1 - 2.0 * slope_min) / alpha if alpha > 0.0 else 0.0
    gain = c + alpha * abs(z) - b1
    mag = (abs(z) - target) / gain if gain > 0.0 else du_recover
    mag = min(du_recover, max(mag, slope_min))
    return s * mag, INFEASIBLE, False, slope_nat


def duhem_branch_step(d: float, z: float, alpha: float, c: float, b1: float, travel: float,
                      latched: bool, *, anticipate: bool = True, safety: float = 0.3,
                      margin: float = 1e-4, slope_min: float = 1e-3,
                      du_recover: float = 0.01) -> tuple[float, str, bool, float]:
    """:func:`solve_step` with the branch by name (see there for the arguments)."""
    du, branch, latched, slope = solve_step(d, z, alpha, c, b1, travel, latched, anticipate,
                                            safety, margin, slope_min, du_recover)
    return du, BRANCHES[branch], latched, slope
