"""Closed-loop simulator: step order, causality, divergence stop, determinism."""


import numpy as np
import pytest

from hysteresis_control.core.gnnc import GaussianNetworkController
from hysteresis_control.core.plant import DiscreteTransferFunction
from hysteresis_control.core.references import Sine
from hysteresis_control.core.simulator import TOPICS, ClosedLoop, DivergenceError


class EchoController:
    """w(k) = x_d(k) + 10·y(k): both inputs visible in the output."""

    def step(self, x_d, y, adapt=True):
        return x_d + 10.0 * y


class Doubling:
    """Compensator u = 2w that records the v it learns from."""

    def __init__(self):
        self.learned = []

    def step(self, w):
        return 2.0 * w

    def learn(self, v, u=None, adapt=True):
        self.learned.append(v)


class Offset:
    """Actuator v = u + 1."""

    def step(self, u):
        return u + 1.0


class Identity:
    """Actuator and compensator v = u = w."""

    def step(self, u):
        return u

    def learn(self, v, u=None, adapt=True):
        pass


def test_step_order_and_causality_in_closed_form():
    plant = DiscreteTransferFunction((1.0,), (1.0,), delay=1)  # y(k+1) = v(k)
    comp = Doubling()
    loop = ClosedLoop(EchoController(), comp, Offset(), plant, Sine(), ts=1e-3)
    tr = loop.run(steps=5)
    xd = np.sin(np.arange(5) * 1e-3)
    y = np.zeros(5)
    for k in range(4):  # y(k+1) = 2(x_d(k) + 10 y(k)) + 1
        y[k + 1] = 2.0 * (xd[k] + 10.0 * y[k]) + 1.0
    np.testing.assert_allclose(tr["y"], y, rtol=1e-15)
    np.testing.assert_allclose(tr["w"], xd + 10.0 * y, rtol=1e-15)
    np.testing.assert_allclose(tr["v"], 2.0 * tr["w"] + 1.0, rtol=1e-15)
    np.testing.assert_allclose(comp.learned, tr["v"], rtol=0)  # learn(v(k)) after the plant
    np.testing.assert_allclose(tr["compensation_error"], tr["w"] - tr["v"])
    np.testing.assert_allclose(tr["tracking_error"], y - xd)
    assert set(tr) == set(TOPICS)
    assert np.all(np.isnan(tr["sliding_surface"]))  # this controller has no s


def test_second_run_continues_time_and_state():
    plant = DiscreteTransferFunction((1.0,), (1.0,), delay=1)
    one = ClosedLoop(EchoController(), Doubling(), Offset(), plant, Sine())
    a = one.run(steps=3)
    b = one.run(steps=2)
    np.testing.assert_allclose(b["t"], [3e-3, 4e-3])
    assert b["y"][0] == pytest.approx(2.0 * (a["w"][-1] / 1.0) + 1.0)


def test_divergence_stops_with_the_step_and_partial_trajectory():
    plant = DiscreteTransferFunction((1.0,), (1.0, -2.0), delay=1)  # y(k+1) = 2y(k) + v(k)
    loop = ClosedLoop(EchoController(), Doubling(), Offset(), plant, Sine(), divergence_bound=100.0)
    with pytest.raises(DivergenceError, match="step 2 ") as info:
        loop.run(steps=50)
    # y(1) = 1, y(2) = 2 + 2(x_d(1) + 10) + 1 ≈ 23, y(3) ≈ 46 + 2·230 + 1 > 100: k = 2.
    assert info.value.step == 2
    assert info.value.trajectory.steps == 3
    assert info.value.value > 100.0


def test_progress_is_reported_and_runs_are_deterministic():
    def make():
        num, den = (5.4735, 5.464), (1.0, -1.9948, 0.99478)
        plant = DiscreteTransferFunction(num, den, 1, 1e-7)
        ctrl = GaussianNetworkController(order=2)
        return ClosedLoop(ctrl, Identity(), Identity(), plant, Sine(amplitude=0.01))
    calls = []
    a = make().run(duration=0.5, progress=lambda done, total: calls.append((done, total)))
    b = make().run(duration=0.5)
    assert calls[-1] == (500, 500)
    np.testing.assert_array_equal(a["y"], b["y"])
    assert np.all(np.isfinite(a["sliding_surface"])) and np.all(a["modulation"] >= 0.0)


def test_run_argument_checks():
    loop = ClosedLoop(EchoController(), Doubling(), Offset(),
                      DiscreteTransferFunction((1.0,), (1.0,)), Sine())
    with pytest.raises(ValueError, match="exactly one"):
        loop.run()
    with pytest.raises(ValueError, match="steps"):
        loop.run(steps=-1)
    with pytest.raises(ValueError, match="ts"):
        ClosedLoop(None, None, None, None, None, ts=0.0)
