"""build_compensator makes every baseline from its parameters, and they run in the shipped loop."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hysteresis_control import build
from hysteresis_control.core.gain_matched import GainMatchedPassThrough
from hysteresis_control.core.inverse_backlash import BacklashInverse
from hysteresis_control.core.inverse_pi import PrandtlIshlinskiiInverse
from hysteresis_control.params import node_parameters, validate


def _compensator(**values):
    return build.build_compensator(validate("drnn_compensator", values))


def test_each_kind_is_built_from_its_parameters():
    pi = _compensator(**{"compensator.kind": "pi_inverse", "inverse.pi_thresholds": (0.0, 0.5),
                         "inverse.pi_weights": (2.0, 1.0)})
    assert isinstance(pi, PrandtlIshlinskiiInverse)
    np.testing.assert_allclose(pi.operator.radii, [0.0, 1.0])
    backlash = _compensator(**{"compensator.kind": "backlash_inverse",
                               "inverse.backlash_width": 0.4,
                               "inverse.backlash_slope": 2.0, "inverse.initial_contact": "lower"})
    assert isinstance(backlash, BacklashInverse) and backlash.v_prev == pytest.approx(2.0 * 0.2)
    fixed = _compensator(**{"compensator.kind": "gain_matched", "gain_matched.slope": 3.1635})
    fitted = _compensator(**{"compensator.kind": "gain_matched"})
    assert isinstance(fixed, GainMatchedPassThrough) and fixed.fit is None and fixed.slope == 3.1635
    assert fitted.fit is not None


@pytest.mark.parametrize("model, kind", [("prandtl_ishlinskii", "pi_inverse"),
                                         ("backlash", "backlash_inverse"),
                                         ("duhem", "gain_matched")])
def test_the_shipped_loop_runs_with_each_baseline(model, kind):
    params = node_parameters(None)
    params["actuator_plant"]["actuator.model"] = model
    params["drnn_compensator"]["compensator.kind"] = kind
    loop = build.build_loop(params)
    trajectory = loop.run(steps=3000)
    assert np.all(np.isfinite(trajectory["y"]))
    if kind == "gain_matched":
        assert 1.0 < loop.compensator.slope < 3.1635  # fitted: below the large-loop slope c
        return
    # v = w exactly, except where the actuator clamped the command (example 7.1 asks a backlash of
    # slope 1 for more than ±10 gives); the inverse follows the clamp and is exact again next step
    u = trajectory["u"]
    clamped = (np.abs(u) >= params["actuator_plant"]["actuator.command_max"]) | \
        (np.abs(np.diff(u, prepend=0.0)) >= params["actuator_plant"]["actuator.slew_limit"])
    assert np.max(np.abs(trajectory["compensation_error"][~clamped])) < 1e-9


BASELINE_PARAMETERS = {
    "inverse.pi_thresholds": st.lists(st.floats(0.0, 5.0), max_size=6).map(lambda r: (0.0, *r)),
    "inverse.backlash_width": st.floats(0.0, 1e3),
    "inverse.backlash_slope": st.floats(1e-6, 1e6),
    "inverse.initial_contact": st.sampled_from(("centre", "upper", "lower")),
    "gain_matched.slope": st.one_of(st.just(0.0), st.floats(1e-6, 1e6)),
}
EXTREMES = st.sampled_from((math.nan, math.inf, -math.inf, 1e308))
TARGETS = st.lists(st.one_of(st.floats(-1e6, 1e6), EXTREMES), min_size=1, max_size=60)


@settings(max_examples=60, deadline=None)
@given(kind=st.sampled_from(("pi_inverse", "backlash_inverse", "gain_matched")),
       values=st.fixed_dictionaries(BASELINE_PARAMETERS), w=TARGETS, data=st.data())
def test_no_baseline_ever_returns_nan(kind, values, w, data):
    # positive PI weights: the partial sums of an invertible operator (others are refused at build)
    values["inverse.pi_weights"] = tuple(data.draw(st.floats(1e-3, 1e3))
                                         for _ in values["inverse.pi_thresholds"])
    comp = _compensator(**{"compensator.kind": kind, **values})
    for x in w:
        u = comp.step(x)
        assert math.isfinite(u)
        comp.learn(data.draw(st.one_of(st.floats(-1e6, 1e6), st.just(math.nan))),
                   data.draw(st.one_of(st.none(), st.floats(-1e6, 1e6))))
    assert math.isfinite(comp.diagnostics()["residual"]) and not comp.diagnostics()["diverged"]
