"""The Duhem model's math: (4.2), its one-sided slopes, its one-step inverse, R(ζ)."""

import math

import numpy as np
import pytest

from hysteresis_control.core.duhem import (
    duhem_branch_step,
    duhem_output,
    one_sided_slope,
    reversal_rise,
)

ALPHA, C, B1 = 1.0, 3.1635, 0.345


@pytest.mark.parametrize("u_prev, v_prev", [(0.0, 0.0), (0.8, 0.5), (0.8, 2.3), (-0.4, 0.9)])
@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_one_sided_slope_is_the_difference_quotient_of_4_2(u_prev, v_prev, direction):
    # (4.2) is piecewise linear in Δu: the quotient of any step of one sign is the slope.
    du = direction * 1e-3
    quotient = (duhem_output(u_prev + du, u_prev, v_prev, ALPHA, C, B1) - v_prev) / du
    z = C * u_prev - v_prev
    assert one_sided_slope(z, direction, ALPHA, B1) == pytest.approx(quotient, rel=1e-9)


def _solves_4_2(d, z, du):
    """v(k) of (4.2) after the move du equals v(k−1) + d (state with u(k−1) = 0)."""
    v_prev = -z       # z = c·0 − v(k−1)
    return duhem_output(du, 0.0, v_prev, ALPHA, C, B1) - v_prev == pytest.approx(d, rel=1e-12)


def test_branch_solutions_zero_one_two():
    # |z| < B1: one solution, natural direction, slope > 0
    du, br, _, sl = duhem_branch_step(0.01, 0.1, ALPHA, C, B1, math.inf, False)
    assert br == "natural" and du > 0 and _solves_4_2(0.01, 0.1, du)
    # z > B1 and d > 0: two solutions; far from a peak -> natural, near a peak -> reversal
    du, br, latched, sl = duhem_branch_step(0.01, 2.0, ALPHA, C, B1, math.inf, False)
    assert br == "natural" and du > 0 and not latched and _solves_4_2(0.01, 2.0, du)
    du, br, latched, sl = duhem_branch_step(0.01, 2.0, ALPHA, C, B1, 0.01, False)
    assert br == "reversal" and du < 0 and latched and _solves_4_2(0.01, 2.0, du)
    assert du * sl == pytest.approx(0.01)
    # latched, the reversal holds however far the peak of w seems
    _, br, latched, _ = duhem_branch_step(0.01, 2.0, ALPHA, C, B1, math.inf, True)
    assert br == "reversal" and latched
    # z > B1 and d < 0: no solution -> a bounded move towards w (down)
    du, br, latched, _ = duhem_branch_step(-0.01, 2.0, ALPHA, C, B1, math.inf, True)
    assert br == "infeasible" and -0.01 - 1e-12 <= du < 0 and not latched
    assert duhem_branch_step(0.0, 2.0, ALPHA, C, B1, math.inf, False)[:2] == (0.0, "hold")


def test_reversal_rise_matches_integrated_branch():
    z = 2.44
    # integrate the down-branch of (4.2) with tiny steps until z = B1/alpha
    u, v = z / C, 0.0
    v0, du = v, 1e-6
    while C * u - v > B1 / ALPHA:
        v = duhem_output(u - du, u, v, ALPHA, C, B1)
        u -= du
    # the forward difference is first order in the step: 1e-6 of a rise of ~0.2
    assert reversal_rise(z, ALPHA, C, B1) == pytest.approx(v - v0, rel=1e-4)
    assert reversal_rise(0.2, ALPHA, C, B1) == 0.0
    assert reversal_rise(z, 0.0, C, B1) == 0.0


def test_reversal_rise_is_the_integral_of_the_branch_slope():
    # dv/dζ = (αζ − B1)/(αζ + c − B1) from B1/α to ζ, by quadrature.
    from scipy.integrate import quad

    for zeta in (0.5, 1.0, 2.44, 6.0):
        integral, _ = quad(lambda s: (ALPHA * s - B1) / (ALPHA * s + C - B1), B1 / ALPHA, zeta,
                           epsabs=1e-13, epsrel=1e-13)
        assert reversal_rise(zeta, ALPHA, C, B1) == pytest.approx(integral, rel=1e-10)
    assert np.isfinite(reversal_rise(1e6, ALPHA, C, B1))
