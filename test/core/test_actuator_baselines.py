"""exact_inverse_for and mean_slope against the actuator models they are made for."""

import numpy as np
import pytest
from baseline_signals import fitted, signals

from hysteresis_control.core.actuator_baselines import exact_inverse_for, mean_slope
from hysteresis_control.core.compensator import compensate
from hysteresis_control.core.hysteresis import (
    Backlash,
    DuhemHysteresis,
    HystereticActuator,
    PrandtlIshlinskii,
)
from hysteresis_control.core.inverse import DuhemInverse
from hysteresis_control.core.inverse_backlash import BacklashInverse
from hysteresis_control.core.inverse_pi import PrandtlIshlinskiiInverse

ACTUATORS = {
    "duhem_other": lambda: DuhemHysteresis(alpha=2.0, c=1.5, b1=0.6, v0=0.2, u0=0.1),
    "pi": lambda: PrandtlIshlinskii((0.0, 0.1, 0.5), (0.5, 0.8, 0.4), linear_gain=0.3),
    "backlash_upper": lambda: Backlash(0.4, 1.5, "upper", u0=0.2),
}


def _large_loop_slope(actuator, amplitude=30.0):
    u = amplitude * np.sin(np.arange(1, 20001) * 1e-3)
    fit = fitted(u, actuator.run(u))
    return fit.s_uv / fit.s_uu


@pytest.mark.parametrize("name, kind", [("duhem_other", DuhemInverse),
                                        ("pi", PrandtlIshlinskiiInverse),
                                        ("backlash_upper", BacklashInverse)])
def test_exact_inverse_is_the_models_inverse(name, kind):
    inverse = exact_inverse_for(ACTUATORS[name]())
    assert isinstance(inverse, kind)
    # a slow sine about the actuator's rest point: within reach of the Duhem model step by step
    w = ACTUATORS[name]().step(ACTUATORS[name]().u_applied) + 0.5 * signals(1.0)["sine"]
    _, v = compensate(inverse, ACTUATORS[name](), w)
    assert np.max(np.abs(v - w)) < (1e-4 if kind is DuhemInverse else 1e-12)


@pytest.mark.parametrize("name", ACTUATORS)
def test_mean_slope_is_the_slope_of_large_loops(name):
    expected = mean_slope(ACTUATORS[name]())
    assert _large_loop_slope(ACTUATORS[name]()) == pytest.approx(expected, rel=0.01)


def test_mean_slopes_are_the_analytic_ones():
    assert mean_slope(DuhemHysteresis()) == 3.1635
    assert mean_slope(DuhemHysteresis(alpha=0.0, b1=0.4)) == 0.4  # v = B1 u
    assert mean_slope(ACTUATORS["pi"]()) == pytest.approx(0.3 + 0.5 + 0.8 + 0.4)
    assert mean_slope(ACTUATORS["backlash_upper"]()) == 1.5


def test_duhem_branches_run_parallel_to_v_equals_c_u():
    # far along a rise, dv/du = c and v − c u = −(c − B1)/α (module docstring of actuator_baselines)
    alpha, c, b1 = 1.0, 3.1635, 0.345
    u = np.linspace(0.0, 20.0, 200001)
    v = DuhemHysteresis(alpha, c, b1).run(u)
    assert (v[-1] - v[-2]) / (u[-1] - u[-2]) == pytest.approx(c, rel=1e-6)
    assert v[-1] - c * u[-1] == pytest.approx(-(c - b1) / alpha, rel=1e-3)


def test_an_unknown_model_has_neither():
    class Linear(HystereticActuator):
        def _advance(self, u):
            return u

    with pytest.raises(TypeError):
        exact_inverse_for(Linear())
    with pytest.raises(TypeError):
        mean_slope(Linear())
