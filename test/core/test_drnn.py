"""DRNN of chapters 3–4: activation bounds, the Q recursion as exact gradient, rate formulas."""

import math

import numpy as np
import pytest

from hysteresis_control.core.drnn import (
    DiagonalRecurrentNet,
    DRNNIdentifier,
    fixed_input_weights,
    input_weight_bound,
    input_weight_bound_exact,
    lr_bound_gradient,
    lr_bound_input,
    lr_bound_output,
    lr_compensator_thesis,
    lr_identifier,
    normalised_rate,
    sigmoid,
    sigmoid_prime,
)
from hysteresis_control.core.hysteresis import DuhemHysteresis


def test_sigmoid_range_and_derivative_bounds():
    s = np.linspace(-8, 8, 4001)
    f, fp = sigmoid(s), sigmoid_prime(s)
    assert np.all(f > 1.0) and np.all(f < 2.0)           # (3.12)
    assert np.all(fp > 0.0) and np.all(fp <= 0.5)          # (3.14)
    assert sigmoid(0.0) == pytest.approx(1.5) and sigmoid_prime(0.0) == pytest.approx(0.5)
    # f' is the derivative of f (3.13)
    h = 1e-6
    assert np.allclose((sigmoid(s + h) - sigmoid(s - h)) / (2 * h), fp, atol=1e-8)
    assert np.allclose(fp, 0.5 / np.cosh(s) ** 2)
    assert sigmoid_prime(1e4) == 0.0  # no overflow


def _run(net, seq):
    net.reset_state()
    out = [net.forward(x) for x in seq]
    return np.array(out)


def test_q_recursion_is_exact_gradient_vs_central_differences():
    rng = np.random.default_rng(3)
    n_in, n_h, K = 3, 4, 40
    wi = rng.normal(0, 0.6, (n_in, n_h))
    wo = rng.normal(0, 0.8, n_h)
    seq = np.column_stack([np.sin(0.3 * np.arange(K)), rng.normal(0, 1, K), np.ones(K)])
    net = DiagonalRecurrentNet(n_in, n_h, input_weights=wi, output_weights=wo)
    _run(net, seq)
    g_i, g_o = net.grad_input().copy(), net.grad_output().copy()
    h = 1e-6
    for i in range(n_in):
        for j in range(n_h):
            out = []
            for sgn in (+1, -1):
                w = wi.copy()
                w[i, j] += sgn * h
                out.append(
                    _run(DiagonalRecurrentNet(n_in, n_h, input_weights=w, output_weights=wo), seq)[
                        -1
                    ]
                )
            fd = (out[0] - out[1]) / (2 * h)
            assert g_i[i, j] == pytest.approx(fd, rel=1e-6, abs=1e-9), (i, j)
    for j in range(n_h):
        out = []
        for sgn in (+1, -1):
            w = wo.copy()
            w[j] += sgn * h
            out.append(
                _run(DiagonalRecurrentNet(n_in, n_h, input_weights=wi, output_weights=w), seq)[-1]
            )
        assert g_o[j] == pytest.approx((out[0] - out[1]) / (2 * h), rel=1e-7, abs=1e-9)


def test_learning_rate_formulas_hand_values():
    assert lr_bound_gradient(4.0) == pytest.approx(0.5)  # (4.13): 2/4
    assert lr_bound_gradient(4.0, y_s=2.0) == pytest.approx(0.125)  # (5.10): 2/(4*4)
    assert lr_bound_output(5) == pytest.approx(0.1)  # (4.19a): 1/(2*5)
    assert lr_bound_output(5, y_s=2.0) == pytest.approx(0.025)  # (5.17a)
    assert lr_bound_input(3, 5, 0.5, 2.0) == pytest.approx(2 / (8 * 0.25 * 4))  # (4.19b) = 0.25
    so, si, eta = lr_identifier(3, 5, theta=2.0, omega=0.5)  # (4.22–4.24)
    assert so == pytest.approx(0.1) and si == pytest.approx(25 / (8 * 16))
    assert eta == pytest.approx(0.5 * 0.1)
    so, si, eta = lr_compensator_thesis(3, 7, theta=4.0, omega=0.9)  # (5.31–5.33)
    assert so == pytest.approx(1 / 7) and si == pytest.approx(4 * 49 / (10 * 256))
    assert eta == pytest.approx(0.9 * 4 * 49 / 2560)
    assert (
        input_weight_bound(4.0) == pytest.approx(0.25) and input_weight_bound(0.3) == 1.0
    )  # (4.39/40)
    assert input_weight_bound_exact(1.5, 1.0, 0.25) == pytest.approx(2.5 / 1.25)  # (4.38)
    assert normalised_rate(1.0, 3.0, 2.0, eps=0.0) == pytest.approx(1 / 12)
    with pytest.raises(ValueError):
        lr_identifier(3, 5, 1.0, omega=1.0)


def test_fixed_input_weights_respect_bound():
    for spread in (True, False):
        wi = fixed_input_weights(3, 5, theta=4.0, spread=spread)
        assert np.all(np.abs(wi[:2]) <= 0.25 + 1e-12) and np.all(np.abs(wi[2]) <= 1.0)


def test_fixed_variant_never_moves_input_weights_and_output_update_is_4_30():
    net = DiagonalRecurrentNet(
        3, 5, input_weights=fixed_input_weights(3, 5, 2.0), adapt_input_weights=False
    )
    wi0 = net.W_I.copy()
    wo0 = net.W_o.copy()
    net.forward([0.3, -0.1, 1.0])
    x = net.X.copy()
    net.update(0.2, eta_o=0.1, eta_i=0.5)
    assert np.array_equal(net.W_I, wi0)
    assert np.allclose(net.W_o, wo0 + 0.1 * 0.2 * x)


def test_identifier_learns_duhem_loop_and_sensitivity():
    ts, A = 1e-3, 1.0
    n = int(2 * 2 * math.pi / ts)
    u = A * np.sin(np.arange(1, n + 1) * ts)
    h = DuhemHysteresis()
    idf = DRNNIdentifier(variant="fixed", theta=2.0, spread_input_weights=False)
    err = []
    for x in u:
        idf.predict(x)
        err.append(idf.learn(h.step(x)))
    err = np.abs(err[-n // 2 :])
    assert np.all(np.isfinite(err)) and err.max() < 5e-3
    assert math.isfinite(idf.sensitivity())


def test_state_dict_roundtrip_and_shape_check():
    net = DiagonalRecurrentNet(3, 7, init_weight=0.1)
    net.forward([1.0, 2.0, 1.0])
    other = DiagonalRecurrentNet(3, 7)
    other.load_state_dict(net.state_dict())
    assert np.array_equal(other.W_I, net.W_I) and np.array_equal(other.X, net.X)
    with pytest.raises(ValueError):
        DiagonalRecurrentNet(3, 5).load_state_dict(net.state_dict())
