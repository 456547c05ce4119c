"""RLS of the Duhem parameters: identification from a Duhem actuator, the textbook matrix form."""

import math

import numpy as np
import pytest

from hysteresis_control.core.duhem_rls import DuhemParameterRLS
from hysteresis_control.core.hysteresis import DuhemHysteresis


def test_identifies_the_duhem_parameters_of_the_actuator():
    h, est = DuhemHysteresis(), DuhemParameterRLS()
    u_prev = v_prev = 0.0
    for k in range(1, 4000):
        u = 1.5 * math.sin(k * 2e-3)
        v = h.step(u)
        est.update(u - u_prev, u_prev, v_prev, v - v_prev)
        u_prev, v_prev = u, v
    # (4.2) is exactly linear in (αc, α, B1): on noise-free samples what is left is the
    # prior p0 with P = p_cov·I, weighed down by the forgetting (measured ~1e-6)
    assert est.params() == pytest.approx((1.0, 3.1635, 0.345), rel=1e-5)


def test_rls_step_equals_the_textbook_matrix_form():
    rng = np.random.default_rng(3)
    est = DuhemParameterRLS(p_cov=10.0, lam=0.95)
    p, P = est.p.copy(), est.P.copy()
    bounded = 0
    for k in range(600):
        du, u_prev, v_prev, dv = rng.normal(scale=(1e-3, 1.0, 3.0, 3e-3))
        if k >= 300:        # excitation of p3 only: P winds up along p1, p2 until the bound
            u_prev = v_prev = 0.0
        est.update(du, u_prev, v_prev, dv)
        phi = np.array([abs(du) * u_prev, -abs(du) * v_prev, du]) / est.du_ref
        gain = P @ phi / (est.lam + phi @ P @ phi)
        p = p + gain * (dv / est.du_ref - phi @ p)
        P = (P - np.outer(gain, phi @ P)) / est.lam
        P = 0.5 * (P + P.T)
        bounded += np.trace(P) > 3.0 * est.p_cov
        P *= min(1.0, 3.0 * est.p_cov / np.trace(P))
        np.testing.assert_allclose(est.p, p, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(est.P, P, rtol=1e-9, atol=1e-9)
    assert bounded > 100 and np.trace(est.P) <= 3.0 * est.p_cov * (1 + 1e-12)


def test_moves_below_du_min_and_non_finite_samples_are_skipped():
    est = DuhemParameterRLS(du_min=1e-6)
    est.update(1e-7, 0.0, 0.0, 1e-7)
    est.update(1e-3, 0.0, 0.0, math.nan)
    assert est.n == 0 and np.array_equal(est.p, est.p0)
    est.update(1e-3, 0.0, 0.0, 1e-3)
    assert est.n == 1
    est.reset()
    assert est.n == 0 and np.array_equal(est.P, np.eye(3) * est.p_cov)
