"""Exact Duhem inverse and pass-through: the reference compensators."""

import math

import numpy as np
import pytest

from hysteresis_control.core.compensator import compensate, duhem_branch_step, reversal_rise
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.core.inverse import DuhemInverse, PassThrough


def _loop(comp, w):
    return compensate(comp, DuhemHysteresis(), w)[1]


@pytest.mark.parametrize("amp", [1.0, 3.0])
def test_inverse_tracks_sine_tightly(amp):
    w = amp * np.sin(np.arange(1, 8001) * 1e-3)
    v = _loop(DuhemInverse(), w)
    assert np.max(np.abs(w - v)) < 1e-4 * 2 * amp


def test_without_anticipation_the_turning_point_overshoots():
    w = 2.0 * np.sin(np.arange(1, 8001) * 1e-3)
    v = _loop(DuhemInverse(anticipate=False), w)
    assert np.max(np.abs(w - v)) > 0.1


def test_branch_solutions_zero_one_two():
    a, c, b1 = 1.0, 3.1635, 0.345
    # |z| < B1: one solution, natural direction, slope > 0
    du, br, _, sl = duhem_branch_step(0.01, 0.1, a, c, b1, math.inf, False)
    assert br == "natural" and du > 0 and du * sl == pytest.approx(0.01)
    # z > B1 and d > 0: two solutions; far from a peak -> natural, near a peak -> reversal (du < 0)
    du, br, latched, sl = duhem_branch_step(0.01, 2.0, a, c, b1, math.inf, False)
    assert br == "natural" and du > 0
    du, br, latched, sl = duhem_branch_step(0.01, 2.0, a, c, b1, 0.01, False)
    assert br == "reversal" and du < 0 and latched and du * sl == pytest.approx(0.01)
    # z > B1 and d < 0: no solution -> bounded move towards w (down)
    du, br, _, _ = duhem_branch_step(-0.01, 2.0, a, c, b1, math.inf, False)
    assert br == "infeasible" and -0.01 - 1e-12 <= du < 0


def test_reversal_rise_matches_integrated_branch():
    a, c, b1, z = 1.0, 3.1635, 0.345, 2.44
    # integrate the down-branch of (4.2) with tiny steps until z = B1/alpha
    u, v = (z + 0.0) / c, 0.0
    v0, du = v, 1e-6
    while c * u - v > b1 / a:
        zz = c * u - v
        v += a * du * zz - b1 * du
        u -= du
    assert reversal_rise(z, a, c, b1) == pytest.approx(v - v0, rel=1e-3)
    assert reversal_rise(0.2, a, c, b1) == 0.0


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
    inv.step(0.3); inv.learn(0.2)
    other = DuhemInverse()
    other.load_state_dict(inv.state_dict())
    assert other.u_prev == inv.u_prev
    with pytest.raises(ValueError):
        other.load_state_dict({"u_prev": float("nan"), "v_prev": 0.0})
