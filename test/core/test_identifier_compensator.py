"""The thesis's §5.2 structure: DRNNC trained through the DRNNI's sensitivity (5.25)."""

import numpy as np
import pytest

from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.core.identifier_compensator import IdentifierDRNNCompensator


def test_linearises_the_thesis_duhem_loop_to_the_chapter_5_claim():
    """Chapter 5's claim for A = 1 (≤ 0.5 % of the range after learning) with y_s from the
    identifier (5.25), where the thesis rule (5.33/5.34) leaves y_s out."""
    w = np.sin(np.arange(0.0, 30.0, 1e-3))
    c = IdentifierDRNNCompensator()
    _, v = compensate(c, DuhemHysteresis(), w)
    tail = slice(int(0.6 * len(w)), None)
    assert not c.diverged
    assert np.max(np.abs(w[tail] - v[tail])) <= 0.005 * np.ptp(w)


def test_update_follows_5_9_with_the_identifiers_sensitivity():
    """One learn() moves W^o by η y_s e X (5.9a) with η = μ/(ε + y_s²‖∂O/∂W‖²)."""
    c = IdentifierDRNNCompensator(n_hidden=3, eps=1e-12)
    c.step(0.5)
    X = c.net.X.copy()
    go, gi = c.net.grad_norm_sq()
    W_o = c.net.W_o.copy()
    v = 0.45
    c.learn(v)
    y_s, e = c.y_s, 0.5 - v
    assert c.y_s_min <= y_s <= c.y_s_max
    eta = c.mu / (1e-12 + y_s * y_s * (go + gi))
    np.testing.assert_allclose(c.net.W_o, W_o + eta * y_s * e * X, rtol=1e-9)


def test_adapt_false_moves_no_weight_and_mu_is_checked():
    c = IdentifierDRNNCompensator()
    u = c.step(0.2)
    before = c.state_dict()
    c.learn(0.1, u, adapt=False)
    for key, value in before.items():
        if key != "memory":
            np.testing.assert_array_equal(c.state_dict()[key], value)
    assert c.residual == pytest.approx(0.1)
    with pytest.raises(ValueError, match="mu"):
        IdentifierDRNNCompensator(mu=2.0)
