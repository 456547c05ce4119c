"""Issue 5.3, divergence: with any parameter values the tables allow, the in-process loop
stays finite, the GNNC and DRNN weights stay inside their projection bounds, and a
run-away DRNN falls back to pass-through, says so, and relearns.

Boundedness, as documented in the core: the GNNC projects each ĉ_i onto [−c_max, c_max]
and ĥ onto [h_min, h_max] (gnnc.py); the DRNN projects every weight onto
[−weight_limit, weight_limit], limits |Δu| to du_max and |u| to command_limit
(compensator.py); the actuator clamps u to its command limits (hysteresis.py).
"""

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hysteresis_control import build
from hysteresis_control.core.compensator import DRNNCompensator
from hysteresis_control.core.simulator import DivergenceError
from hysteresis_control.core.supervisor import SupervisedCompensator
from hysteresis_control.params import node_parameters, spec_for, validate

STEPS = 400


def _in_range(node, name, log=False):
    """Floats over the whole allowed range of a parameter (log-spaced for wide positive ranges)."""
    spec = spec_for(node, name)
    if log:
        return st.floats(math.log10(spec.low), math.log10(spec.high)).map(
            lambda e: min(10.0**e, spec.high)
        )
    return st.floats(spec.low, spec.high, allow_nan=False)


LOG = {
    "gnnc.k_d",
    "gnnc.phi",
    "gnnc.psi",
    "gnnc.lam",
    "gnnc.c_max",
    "drnn.mu",
    "drnn.weight_limit",
    "drnn.du_max",
    "drnn.command_limit",
    "drnn.diverge_residual",
    "reference.omega",
}
# The table allows θ < 1 and β < 0.225/l that the lattice refuses ((6.29), (6.30)); reported
# to the lead, drawn from what the core accepts here.
# Structural sizes are drawn small: the lattice has Π(2(m_i+l)+1) nodes, which the full
# ranges would make gigabytes; its maths does not depend on the size.
CONTROLLER = {
    **{
        n: _in_range("gnnc_controller", n, n in LOG)
        for n in (
            "gnnc.k_d",
            "gnnc.k_a",
            "gnnc.k_sl",
            "gnnc.phi",
            "gnnc.gamma",
            "gnnc.psi",
            "gnnc.lam",
            "gnnc.c_max",
            "reference.amplitude",
            "reference.omega",
            "reference.fade_in",
        )
    },
    "gnnc.beta": st.floats(math.log10(0.25), 3.0).map(lambda e: 10.0**e),
    "gnnc.theta": st.floats(0.0, 3.0).map(lambda e: 10.0**e),
    # Runs are 0.4 s long: a longer fade-in would hardly move the reference.
    "reference.fade_in": st.floats(0.0, 1.0),
    "gnnc.truncation": st.integers(1, 5),
    "gnnc.region_nodes": st.tuples(st.integers(1, 8).map(float)),
}
COMPENSATOR = {
    **{
        n: _in_range("drnn_compensator", n, n in LOG)
        for n in (
            "drnn.mu",
            "drnn.init_weight",
            "drnn.safety",
            "drnn.weight_limit",
            "drnn.du_max",
            "drnn.command_limit",
            "drnn.diverge_residual",
        )
    },
    "drnn.learning_rule": st.sampled_from(("normalised", "thesis")),
    "drnn.anticipate": st.booleans(),
    "drnn.n_hidden": st.integers(1, 20),
    "drnn.omega": _in_range("drnn_compensator", "drnn.omega"),
    "drnn.diverge_steps": st.integers(1, 10**4),
    "fallback.holdoff": st.floats(1e-3, 0.2),
}


def _assert_finite(values, what):
    values = np.asarray(values, dtype=float)
    assert np.all(np.isfinite(values)), f"{what}: {values[~np.isfinite(values)][:5]}"


@settings(
    max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(controller=st.fixed_dictionaries(CONTROLLER), compensator=st.fixed_dictionaries(COMPENSATOR))
def test_no_nan_anywhere_and_weights_stay_bounded(controller, compensator):
    # The table lets |init_weight| exceed weight_limit, and the network starts outside its
    # own projection box then (reported); the property holds from a start inside it.
    assume(abs(compensator["drnn.init_weight"]) <= compensator["drnn.weight_limit"])
    params = node_parameters(None)
    params["gnnc_controller"] = validate("gnnc_controller", controller)
    params["drnn_compensator"] = validate("drnn_compensator", compensator)
    loop = build.build_loop(params)
    try:
        trajectory = loop.run(steps=STEPS)
    except DivergenceError as exc:
        # Only a finite y beyond the simulator's bound may stop the run (the plant of
        # example 7.1 has a pole at 1.0026: open loop, bounded v can still drive y far).
        assert math.isfinite(exc.value), str(exc)
        trajectory = exc.trajectory
    for name in (
        "reference",
        "y",
        "w",
        "u",
        "v",
        "tracking_error",
        "compensation_error",
        "sliding_surface",
        "modulation",
    ):
        _assert_finite(trajectory[name], name)
    p_c, p_d = params["gnnc_controller"], params["drnn_compensator"]
    assert np.all(np.abs(trajectory["u"]) <= p_d["drnn.command_limit"])
    state = loop.controller.state_dict()
    _assert_finite(state["c_hat"], "c_hat")
    assert np.all(np.abs(state["c_hat"]) <= p_c["gnnc.c_max"])
    assert p_c["gnnc.h_min"] <= float(state["h_hat"]) <= p_c["gnnc.h_max"]
    weights = loop.compensator.state_dict()
    for key in ("W_I", "W_o"):
        _assert_finite(weights[key], key)
        assert np.all(np.abs(weights[key]) <= p_d["drnn.weight_limit"]), key


def test_runaway_falls_back_to_pass_through_and_relearns():
    # A stuck actuator (v = 0 whatever u is) while w ramps: the residual runs away.
    p = node_parameters(None)["drnn_compensator"]
    drnn = {k[5:]: v for k, v in p.items() if k.startswith("drnn.")}
    inner = DRNNCompensator(**{**drnn, "diverge_steps": 5})
    initial = inner.state_dict()
    holdoff = 50
    supervised = SupervisedCompensator(inner, holdoff_steps=holdoff)
    k = 0
    while not supervised.in_fallback:
        supervised.step(0.01 * k)
        supervised.learn(0.0)
        k += 1
        assert k < 100, "the run-away was not detected"
    assert supervised.fallbacks == 1 and supervised.diagnostics()["fallback"] is True
    # The learner was reset to its initial weights ...
    for key in ("W_I", "W_o"):
        np.testing.assert_array_equal(supervised.state_dict()[key], initial[key])
    # ... and for the hold-off u = w exactly (clipped to command_limit).
    limit = drnn["command_limit"]
    for j in range(holdoff):
        w = 2 * limit if j == 0 else 0.3 * math.sin(0.1 * j)
        assert supervised.step(w) == min(w, limit)
        supervised.learn(w)
    # Then the network takes over again and adapts.
    assert not supervised.in_fallback and supervised.diagnostics()["fallback"] is False
    for j in range(20):
        supervised.step(0.1 + 0.01 * j)
        supervised.learn(0.1 + 0.01 * j)
    assert not np.array_equal(supervised.state_dict()["W_o"], initial["W_o"])
