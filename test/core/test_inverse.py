"""Exact Duhem inverse and pass-through: the reference compensators."""

import math

import numpy as np
import pytest

from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.core.inverse import DuhemInverse, PassThrough


def _loop(comp, w):
    return compensate(comp, DuhemHysteresis(), w)[1]


@pytest.mark.parametrize("amp", [1.0, 3.0])
def test_inverse_tracks_sine_tightly(amp):
    w = amp * np.sin(np.arange(1, 8001) * 1e-3)
    v = _loop(DuhemInverse(), w)
    # exact from the first sample: measured 1e-16 of the range at A = 1, 3e-7 at A = 3
    assert np.max(np.abs(w - v)) < 1e-6 * 2 * amp


def test_without_anticipation_the_turning_point_overshoots():
    w = 2.0 * np.sin(np.arange(1, 8001) * 1e-3)
    v = _loop(DuhemInverse(anticipate=False), w)
    assert np.max(np.abs(w - v)) > 0.1


def test_nonfinite_inputs_hold_last_output():
    for comp in (DuhemInverse(), PassThrough()):
        u1 = comp.step(0.5)
        comp.learn(0.4)
        assert comp.step(float("nan")) == u1
        comp.learn(float("inf"))
        assert math.isfinite(comp.step(0.6))


def test_passthrough_and_state_dict():
    p = PassThrough()
    assert p.step(0.7) == 0.7
    p.learn(0.5)
    assert p.diagnostics()["residual"] == pytest.approx(0.2)
    inv = DuhemInverse()
    inv.step(0.3)
    inv.learn(0.2)
    other = DuhemInverse()
    other.load_state_dict(inv.state_dict())
    assert other.u_prev == inv.u_prev
    with pytest.raises(ValueError):
        other.load_state_dict({"u_prev": float("nan"), "v_prev": 0.0})
