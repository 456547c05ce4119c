"""GNNC (chapter 6): lattice sizing, Gaussian and truncation, the section-6.4 step, the
compiled kernels against their plain-Python source."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from hysteresis_control.core.gnnc import GaussianLattice, GaussianNetworkController
from hysteresis_control.core.plant import DiscreteTransferFunction

TS = 1e-3


def test_thesis_lattice_has_961_nodes_and_the_rules_of_6_28_6_29():
    lat = GaussianLattice(dimension=2, beta=2.0, theta=2.0, truncation=4, region_nodes=11)
    assert lat.size == 961 == 31 * 31
    assert lat.delta == pytest.approx(0.125)
    assert lat.sigma_v2 == pytest.approx(4.0 * math.pi)
    # Γ = A grown by ρ = lΔ = 0.5 on each side: nodes from −1.875 to 1.875 (6.31).
    xi = lat.nodes()
    assert xi.min() == pytest.approx(-1.875) and xi.max() == pytest.approx(1.875)


def test_gaussian_matches_closed_form_one_mesh_step_away():
    lat = GaussianLattice(dimension=2, region_nodes=2)
    x = np.array([0.125, 0.0])  # exactly one Δ from the node at the origin
    g = lat.gaussian(x)
    origin = np.flatnonzero(np.all(np.isclose(lat.nodes(), 0.0), axis=1))[0]
    # exp(−π σ_v² Δ²) = exp(−π · 4π / 64) = exp(−π²/16)
    assert g[origin] == pytest.approx(math.exp(-math.pi ** 2 / 16.0), rel=1e-12)


@pytest.mark.parametrize("dimension", [1, 2, 3])
def test_lattice_sum_equals_poisson_summation_value(dimension):
    # Σ_i exp(−πσ²|x − ξ_i|²) over a lattice of step Δ equals (σΔ)^−n up to
    # exp(−π/(σ²Δ²)) = e^−16 (Poisson summation), plus the truncated tail.
    lat = GaussianLattice(dimension=dimension, region_nodes=3)
    lat.weights[:] = 1.0
    rng = np.random.default_rng(1)
    expected = (math.sqrt(lat.sigma_v2) * lat.delta) ** -dimension
    for x in rng.uniform(-0.3, 0.3, size=(5, dimension)):
        got = lat.evaluate(x)
        assert abs(got - expected) <= lat.truncation_bound() + 1e-6 * expected
        assert got < expected  # the truncated sum misses only positive terms


def test_truncated_evaluation_within_bound_of_full_sum():
    lat = GaussianLattice(dimension=2, region_nodes=6)
    rng = np.random.default_rng(2)
    lat.weights[:] = rng.uniform(-3.0, 3.0, lat.size)
    bound = np.abs(lat.weights).max() * lat.truncation_bound()
    assert lat.truncation_bound() < 1e-3  # l = 4 makes ε₃ small
    worst = 0.0
    for x in rng.uniform(-1.0, 1.0, size=(20, 2)):
        full = float(lat.weights @ lat.gaussian(x))
        worst = max(worst, abs(lat.evaluate(x) - full))
    assert 0.0 < worst <= bound


def test_update_adds_scaled_gaussian_and_projects():
    lat = GaussianLattice(dimension=2, region_nodes=3, c_max=0.5)
    x = np.array([0.05, -0.02])
    before = lat.evaluate(x, scale=0.3)  # returns u_ad with the old (zero) weights
    assert before == 0.0
    g = lat.gaussian(x)
    near = np.max(np.abs(lat.nodes() - x), axis=1) <= lat.truncation * lat.delta
    np.testing.assert_allclose(lat.weights[near], np.minimum(0.3 * g[near], 0.5), rtol=1e-12)
    assert np.all(lat.weights[~near] == 0.0)
    lat.evaluate(x, scale=100.0)
    assert lat.weights.max() == 0.5


@pytest.mark.parametrize("kwargs, name", [
    ({"k_d": 0.0}, "k_d"), ({"phi": -1.0}, "phi"), ({"lam": float("nan")}, "lam"),
    ({"h_hat0": 1000.0}, "h_hat0"), ({"order": 4}, "order"), ({"truncation": 0}, "truncation"),
    ({"region_nodes": (1, 2, 3)}, "region_nodes"), ({"beta": 0.0}, "beta")])
def test_invalid_parameters_raise_naming_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        GaussianNetworkController(**kwargs)


def _feed(ctrl, xd_seq, y_seq):
    for xd, y in zip(xd_seq, y_seq):
        w = ctrl.step(xd, y)
    return w


def test_sliding_surface_and_a_r_for_a_known_error_state_order_2():
    lam = 10.0
    ctrl = GaussianNetworkController(order=2, lam=lam, k_a=0.0, gamma=0.0, k_d=100.0, h_hat0=2.0)
    # y = 0, 0.1, 0.3; x_d = 0, 0, 0.05: x̃ = 0.25, x̃' = (0.3−0.1)/ts − 0.05/ts = 150,
    # x_d'' = (0.05 − 0 + 0)/ts² = 5e4.
    w = _feed(ctrl, [0.0, 0.0, 0.05], [0.0, 0.1, 0.3])
    d = ctrl.diagnostics()
    s = lam * 0.25 + 150.0
    a_r = lam * 150.0 - 5e4
    assert d["s"] == pytest.approx(s, rel=1e-9)
    assert d["a_r"] == pytest.approx(a_r, rel=1e-9)
    assert d["u_pd"] == pytest.approx(-100.0 * s - 2.0 * a_r, rel=1e-9)
    assert d["s_delta"] == pytest.approx(s - 0.005)
    # m = 1 far outside A (|x'| = 200 ≫ 1.375), so w = u_pd + u_sl with u_sl = −k_sl.
    assert d["m"] == 1.0 and d["u_sl"] == -10.0
    assert w == pytest.approx(d["u_pd"] - 10.0, rel=1e-12)


def test_sliding_surface_order_3_uses_binomial_weights():
    lam = 4.0
    ctrl = GaussianNetworkController(order=3, lam=lam, k_a=0.0, gamma=0.0)
    ys = [0.0, 1e-3, 3e-3, 6e-3]
    _feed(ctrl, [0.0] * 4, ys)
    e0 = 6e-3
    e1 = (6e-3 - 3e-3) / TS
    e2 = (6e-3 - 2 * 3e-3 + 1e-3) / TS ** 2
    assert ctrl.s == pytest.approx(lam ** 2 * e0 + 2 * lam * e1 + e2, rel=1e-9)
    assert ctrl.diagnostics()["a_r"] == pytest.approx(lam ** 2 * e1 + 2 * lam * e2, rel=1e-9)


def test_modulation_is_piecewise_as_6_19():
    # A = [−1.375, 1.375]², Ψ = 0.2 → w_i = 1.375/1.2; r = |y|/w_1 for a constant y.
    ctrl = GaussianNetworkController(order=2, k_a=0.0, psi=0.2)
    w1 = 1.375 / 1.2
    for y, m in [(0.5 * w1, 0.0), (1.0 * w1, 0.0), (1.1 * w1, 0.5), (1.2 * w1, 1.0), (3.0, 1.0)]:
        ctrl.reset()
        _feed(ctrl, [0.0] * 3, [y] * 3)
        assert ctrl.m == pytest.approx(m, abs=1e-9), y


def test_c_hat_update_descends_on_s_delta():
    ctrl = GaussianNetworkController(order=2, k_a=50.0, gamma=0.0)
    # Constant y above x_d: s = λ·0.01 = 0.1 > Φ, inside A_d (m = 0).
    _feed(ctrl, [0.0] * 3, [0.01] * 3)
    w = ctrl.lattice.weights
    assert w.min() < 0.0 and w.max() == 0.0  # ĉ decreases where g > 0: u_ad lowers w
    g = ctrl.lattice.gaussian([0.01, 0.0])
    near = w != 0.0
    s_delta = 0.1 - 0.005
    np.testing.assert_allclose(w[near], -3 * TS * 50.0 * s_delta * g[near], rtol=1e-9)
    # Inside the boundary layer nothing adapts (dead zone of (6.25)).
    ctrl.reset()
    _feed(ctrl, [0.0] * 3, [1e-4] * 3)
    assert np.all(ctrl.lattice.weights == 0.0)


def test_h_hat_converges_to_the_true_inverse_gain():
    # h·ẍ = v with h = 0.5 (ZOH double integrator, b = 2): ĥ from 1.5 → 0.5 (Lyapunov sign).
    b = 2.0
    plant = DiscreteTransferFunction((b * TS ** 2 / 2, b * TS ** 2 / 2), (1.0, -2.0, 1.0))
    ctrl = GaussianNetworkController(order=2, k_a=0.0, k_sl=0.0, gamma=10.0, h_hat0=1.5, phi=1e-6)
    y = 0.0
    for k in range(20000):
        y = plant.step(ctrl.step(math.sin(3.0 * k * TS), y))
    assert ctrl.h_hat == pytest.approx(0.5, abs=0.01)


def test_paused_adaptation_gives_the_same_w_and_leaves_c_hat_and_h_hat():
    # Outside the dead zone and with a_r != 0 both laws would move (see the two tests above).
    x_d, y = [0.0, 0.001, 0.003], [0.02, 0.02, 0.02]
    adapting, paused = GaussianNetworkController(order=2), GaussianNetworkController(order=2)
    w_adapting = _feed(adapting, x_d, y)
    w_paused = [paused.step(a, b, adapt=False) for a, b in zip(x_d, y)][-1]
    assert np.any(adapting.lattice.weights != 0.0) and adapting.h_hat != 1.0
    assert np.all(paused.lattice.weights == 0.0) and paused.h_hat == 1.0
    assert w_paused != w_adapting   # the adapted ĉ, ĥ already act on the third step
    # u_ad uses the weights from before the update (step 6 precedes step 10), so from the
    # same ĉ, ĥ a paused step returns the adapting step's w.
    fresh = GaussianNetworkController(order=2)
    assert fresh.step(0.0, 0.02, adapt=False) == GaussianNetworkController(order=2).step(0.0, 0.02)


def test_non_finite_input_holds_last_w_and_does_not_adapt():
    ctrl = GaussianNetworkController(order=2)
    w = _feed(ctrl, [0.0, 0.001, 0.002], [0.0, 0.0, 0.0])
    state = ctrl.state_dict()
    assert ctrl.step(float("nan"), 0.0) == w
    assert ctrl.step(0.003, float("inf")) == w
    np.testing.assert_array_equal(ctrl.state_dict()["c_hat"], state["c_hat"])


def test_state_dict_round_trip_and_shape_check():
    a = GaussianNetworkController(order=2)
    _feed(a, np.sin(np.arange(50) * TS), np.zeros(50))
    b = GaussianNetworkController(order=2)
    b.load_state_dict(a.state_dict())
    assert b.h_hat == a.h_hat
    np.testing.assert_array_equal(b.lattice.weights, a.lattice.weights)
    with pytest.raises(ValueError, match="c_hat"):
        b.load_state_dict({"c_hat": np.zeros(5), "h_hat": np.array(1.0)})
    with pytest.raises(ValueError, match="h_hat"):
        GaussianNetworkController(order=3).load_state_dict(
            {"c_hat": np.zeros(31 ** 3), "h_hat": np.zeros(2)})


def test_closed_loop_on_ideal_second_order_plant_tracks():
    # No nonlinearity to learn: h ẍ = v (h = 0.5) behind an ideal actuator. With
    # |s| ~ Φ the error is ~Φ/λ = 5e-4; ĥ starts at 2h and is still adapting, so allow 3Φ/λ.
    b = 2.0
    plant = DiscreteTransferFunction((b * TS ** 2 / 2, b * TS ** 2 / 2), (1.0, -2.0, 1.0))
    ctrl = GaussianNetworkController(order=2, k_d=100.0, lam=10.0)
    y, err = 0.0, []
    for k in range(8000):
        t = k * TS
        x_d = math.sin(t) * min(1.0, t)  # faded in: the plant starts at rest
        err.append(abs(y - x_d))
        y = plant.step(ctrl.step(x_d, y))
    assert max(err[2000:]) < 3 * 0.005 / 10.0


@pytest.mark.parametrize("order", [2, 3])
def test_x_d_n_is_the_nth_derivative_of_a_polynomial_reference(order):
    # ∇^n of a polynomial of degree n is exact: x_d = t^n gives x_d^(n) = n! once n + 1
    # samples are in. With y = x_d the error state is 0, so a_r^(n) = −x_d^(n) (6.11).
    ctrl = GaussianNetworkController(order=order, k_a=0.0, gamma=0.0)
    for k in range(order + 3):
        x_d = (k * TS) ** order
        ctrl.step(x_d, x_d)
        expected = -math.factorial(order) if k >= order else 0.0
        assert ctrl.diagnostics()["a_r"] == pytest.approx(expected, rel=1e-6, abs=1e-9), k
        assert ctrl.s == 0.0


def test_live_gain_takes_effect_next_step_and_is_range_checked():
    ctrl = GaussianNetworkController(order=2, gamma=0.0)   # ĥ stays 1
    _feed(ctrl, [0.0, 0.001], [0.02, 0.02])
    ctrl.k_d = 40.0
    ctrl.step(0.003, 0.02)
    d = ctrl.diagnostics()
    assert ctrl.k_d == 40.0
    assert d["u_pd"] == pytest.approx(-40.0 * d["s"] - 1.0 * d["a_r"], rel=1e-12)   # (6.16)
    with pytest.raises(ValueError, match="k_d"):
        ctrl.k_d = 0.0
    with pytest.raises(AttributeError, match="psi"):
        ctrl.psi = 0.5


# A run through every branch of the step: m = 0, the transition band 0 < m < 1 and m = 1
# (y ramps out of a small A: |y| <= 0.5, A_d: |y| <= 0.417), ĉ at its bound c_max, ĥ
# moving, paused adaptation, a NaN y and the safe state's reference hold.
_TRAJECTORY = """
import json, math
from hysteresis_control.core.gnnc import GaussianNetworkController
runs = {}
for order in (2, 3):
    ctrl = GaussianNetworkController(order=order, region_nodes=4, c_max=0.05, gamma=5.0)
    rows = []
    for k in range(400):
        x_d = 0.3 + 0.3 * k * 1e-3
        y = math.nan if k == 150 else 1.2 * x_d + 0.01
        if k == 200:
            ctrl.hold_reference(x_d)
        w = ctrl.step(x_d, y, adapt=k % 7 != 0)
        rows.append([w] + list(ctrl.diagnostics().values()))
    runs[order] = {"rows": rows, "c_hat": ctrl.lattice.weights.tolist()}
print(json.dumps(runs))
"""


def _run_trajectory(jit: bool) -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="0" if jit else "1")
    done = subprocess.run([sys.executable, "-c", _TRAJECTORY], env=env, check=True,
                          capture_output=True, text=True, timeout=600)
    return json.loads(done.stdout)


def test_compiled_kernels_equal_their_plain_python_source():
    """The same run compiled and as plain Python (NUMBA_DISABLE_JIT, the reference)."""
    compiled, plain = _run_trajectory(jit=True), _run_trajectory(jit=False)
    for order in ("2", "3"):
        rows = np.array(compiled[order]["rows"])
        m, c_hat = rows[:, 5], np.array(compiled[order]["c_hat"])
        assert np.any(m[2:] == 0.0) and np.any((m > 0.0) & (m < 1.0)) and np.any(m == 1.0)
        assert np.abs(c_hat).max() == 0.05
        np.testing.assert_allclose(rows, plain[order]["rows"], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(c_hat, plain[order]["c_hat"], rtol=1e-12, atol=1e-12)
