"""Divergence: with any parameter values the tables allow, for the controller, the
compensator, the actuator and the plant, the in-process loop stays finite, the GNNC and
DRNN weights stay inside their projection bounds, and a run-away DRNN falls back to
pass-through, says so, and relearns.

Boundedness, as documented in the core: the GNNC projects each ĉ_i onto [−c_max, c_max]
and ĥ onto [h_min, h_max] (gnnc.py); the DRNN projects every weight onto
[−weight_limit, weight_limit], limits |Δu| to du_max and |u| to command_limit
(drnn_compensator.py, model_free.py); the actuator clamps u to its command limits (hysteresis.py).
"""

import math

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from hysteresis_control import build
from hysteresis_control.core import safety
from hysteresis_control.core.simulator import DivergenceError
from hysteresis_control.core.supervisor import SupervisedCompensator
from hysteresis_control.params import node_parameters, spec_for, validate
from hysteresis_control.topics import LOOP_TOPICS

#: Long enough for a run-away test of up to DIVERGE_STEPS steps to fire and the hold-off
#: (up to 0.2 s) to end within one run.
STEPS = 2000
DIVERGE_STEPS = 500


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
    # Runs are 2 s long: a longer fade-in would hardly move the reference, and a slower sine
    # than 0.01 rad/s is the same fade-in ramp to them (while its envelope, over one period,
    # 6283 s at the table's 0.001 rad/s, took a second to compute).
    "reference.fade_in": st.floats(0.0, 1.0),
    "reference.omega": st.floats(-2.0, 3.0).map(lambda e: min(10.0**e, 1e3)),
    "gnnc.truncation": st.integers(1, 5),
    "gnnc.region_nodes": st.tuples(st.integers(1, 8).map(float)),
    # A reference beyond the lattice's region is refused at start: with "resize" the lattice
    # would grow to hold amplitudes up to 100 and speeds up to 1e3 rad/s (gigabytes).
    "safety.envelope": st.just("refuse"),
    # 0: the default bound (5 % of the reference's range), which latches most drawn loops in
    # pass-through within their first steps; 1e6 (as the node tests run): the DRNN keeps
    # learning, so its run-away, fallback and relearning are what the run exercises.
    "safety.tracking_bound": st.sampled_from((0.0, 1e6)),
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
            "drnn.correction",
            "drnn.correction_chatter",
            "drnn.v_noise",
        )
    },
    "drnn.learning_rule": st.sampled_from(("duhem_rls", "model_free", "identifier", "thesis")),
    "drnn.anticipate": st.booleans(),
    "drnn.n_hidden": st.integers(1, 20),
    "drnn.omega": _in_range("drnn_compensator", "drnn.omega"),
    "drnn.diverge_steps": st.integers(1, DIVERGE_STEPS),
    "fallback.holdoff": st.floats(1e-3, 0.2),
}


def _stable_or_marginal_denominator(poles):
    """1, a_1, a_2 of A(z⁻¹) with the poles r·e^{±iφ} (r up to 1.01: slightly unstable too)."""
    r, phi = poles
    return (1.0, -2.0 * r * math.cos(phi), r * r)


# The actuator and the plant, over the ranges a user may set. Duhem's (4.2) is stable only
# for α·|Δu| < 2 (the slew limit's description says so): α and the slew limit are drawn
# together within that, everything else over its range.
ACTUATOR = {
    "actuator.model": st.sampled_from(("duhem", "backlash", "prandtl_ishlinskii")),
    "actuator.c": st.floats(-10.0, 10.0),
    "actuator.b1": st.floats(-10.0, 10.0),
    "actuator.backlash_width": st.floats(0.0, 2.0),
    "actuator.backlash_slope": _in_range("actuator_plant", "actuator.backlash_slope", True),
    "actuator.initial_contact": st.sampled_from(("centre", "upper", "lower")),
    "actuator.command_max": st.floats(1e-2, 100.0),
    "plant.numerator": st.tuples(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0)),
    "plant.denominator": st.tuples(st.floats(0.0, 1.01), st.floats(0.0, math.pi)).map(
        _stable_or_marginal_denominator),
    "plant.delay": st.integers(1, 5),
    "plant.gain": st.floats(-9.0, 0.0).map(lambda e: 10.0**e),
}
DUHEM_RATE = st.tuples(st.floats(0.0, 10.0), st.floats(1e-3, 1.0)).filter(
    lambda a_s: a_s[0] * a_s[1] < 2.0)


def _assert_finite(values, what):
    values = np.asarray(values, dtype=float)
    assert np.all(np.isfinite(values)), f"{what}: {values[~np.isfinite(values)][:5]}"


def _loop(controller, compensator, actuator=None, rate=None):
    params = node_parameters(None)
    params["gnnc_controller"] = validate("gnnc_controller", controller)
    params["drnn_compensator"] = validate("drnn_compensator", compensator)
    if actuator is not None:
        alpha, slew = rate
        plant = {**actuator, "actuator.alpha": alpha, "actuator.slew_limit": slew,
                 "actuator.command_min": -actuator["actuator.command_max"]}
        params["actuator_plant"] = validate("actuator_plant", plant)
    return params, build.build_loop(params)


def _inside_the_box(compensator):
    # The table lets |init_weight| exceed weight_limit, and the network starts outside its
    # own projection box then (reported); the property holds from a start inside it.
    limit = compensator["drnn.weight_limit"]
    start = max(-limit, min(limit, compensator["drnn.init_weight"]))
    return {**compensator, "drnn.init_weight": start}


def _probe(supervised):
    """(fallbacks, hold-off steps left) after each step's learn, as the supervisor saw them."""
    seen, learn = [], supervised.learn

    def probed(*args, **kwargs):
        learn(*args, **kwargs)
        seen.append((supervised.fallbacks, supervised.remaining))

    supervised.learn = probed   # the simulator binds compensator.learn when a run starts
    return seen


def _run(params, loop):
    seen = _probe(loop.compensator)
    try:
        trajectory = loop.run(steps=STEPS)
    except DivergenceError as exc:
        # Only a finite y beyond the simulator's bound may stop the run (the plant of
        # example 7.1 has a pole at 1.0026: open loop, bounded v can still drive y far).
        assert math.isfinite(exc.value), str(exc)
        trajectory = exc.trajectory
    return trajectory, seen


def _assert_falls_back_and_relearns(params, supervised, trajectory, seen):
    """Each fallback the supervisor counted, read from the trajectory: u = clip(g·w) for the
    hold-off's steps; then (unless the run or the safe state ended it) the learner takes over."""
    p_d = params["drnn_compensator"]
    gain, limit, hold = p_d["fallback.gain"], p_d["drnn.command_limit"], supervised.holdoff_steps
    u, w = np.asarray(trajectory["u"]), np.asarray(trajectory["w"])
    safe = np.asarray(trajectory["safe_state"]) > 0
    counts = [0] + [fallbacks for fallbacks, _ in seen[: len(u)]]
    fell = [k for k in range(len(u)) if counts[k + 1] > counts[k]]
    assert len(fell) == supervised.fallbacks == supervised.diagnostics()["fallbacks"]
    assert not fell or supervised.last_reason, "a fallback without its reason"
    for k in fell:
        held = slice(k + 1, min(k + 1 + hold, len(u)))
        np.testing.assert_array_equal(u[held], np.clip(gain * w[held], -limit, limit),
                                      err_msg=f"not pass-through after the fallback at {k}")
        if k + hold < len(u) and not safe[: k + hold + 1].any():
            assert seen[k + hold][1] == 0, f"still held {hold} steps after the fallback at {k}"


def _fitting(controller, compensator, actuator, rate):
    """The loop, and whether the lattice refused the drawn reference, which then runs scaled
    into the lattice's region (its envelope is linear in the amplitude)."""
    try:
        return (*_loop(controller, compensator, actuator, rate), False)
    except ValueError as exc:  # refused at start, with the parameters to change
        assert "reference leaves the GNNC lattice" in str(exc), str(exc)
    p = validate("gnnc_controller", controller)
    reference = build.build_reference(p)
    window = safety.envelope_window(reference, lead_in=p["reference.fade_in"])
    envelope = safety.reference_envelope(reference, p["gnnc.order"], p["ts"], *window)
    outside = safety.region_violations(envelope, build.build_controller(p).design_region)
    scale = 0.99 * min(limit / peak for _, peak, limit in outside)
    controller = {**controller, "reference.amplitude": scale * p["reference.amplitude"]}
    return (*_loop(controller, compensator, actuator, rate), True)


@settings(
    max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(controller=st.fixed_dictionaries(CONTROLLER),
       compensator=st.fixed_dictionaries(COMPENSATOR).map(_inside_the_box),
       actuator=st.fixed_dictionaries(ACTUATOR), rate=DUHEM_RATE)
def test_no_nan_anywhere_and_weights_stay_bounded(controller, compensator, actuator, rate):
    params, loop, scaled = _fitting(controller, compensator, actuator, rate)
    if scaled:
        event("refused, then run scaled into the lattice")
    trajectory, seen = _run(params, loop)
    for name in LOOP_TOPICS:      # the simulator records each loop signal under its topic's name
        _assert_finite(trajectory[name], name)
    p_c, p_d = params["gnnc_controller"], params["drnn_compensator"]
    assert np.all(np.abs(trajectory["u"]) <= p_d["drnn.command_limit"])
    state = loop.controller.state_dict()
    _assert_finite(state["c_hat"], "c_hat")
    assert np.all(np.abs(state["c_hat"]) <= p_c["gnnc.c_max"])
    assert p_c["gnnc.h_min"] <= float(state["h_hat"]) <= p_c["gnnc.h_max"]
    weights = loop.compensator.state_dict()
    for key, value in weights.items():
        if key == "memory":      # the w history starts as NaN: no turning point predicted yet
            continue
        _assert_finite(np.asarray(value, dtype=float), key)
        if key.rsplit(".", 1)[-1] in ("W_I", "W_o") and not key.startswith("identifier."):
            # the compensator network's projection (the identifiers' least squares has none)
            assert np.all(np.abs(value) <= p_d["drnn.weight_limit"]), key
    _assert_falls_back_and_relearns(params, loop.compensator, trajectory, seen)
    safe = bool(np.asarray(trajectory["safe_state"]).any())
    event(f"fallbacks: {'some' if loop.compensator.fallbacks else 'none'}"
          f"{', safe state' if safe else ''}")


def test_a_drawn_loop_that_runs_away_falls_back_relearns_and_stays_finite():
    # The property's hardest corner, fixed: the most sensitive run-away test the table
    # allows (residual above its lowest fraction for one step) fires within the run, so the
    # loop goes through fallback, hold-off and relearning, and nothing becomes NaN.
    controller = {"gnnc.k_d": 100.0, "gnnc.region_nodes": (4.0,)}
    lowest = spec_for("drnn_compensator", "drnn.diverge_residual").low
    compensator = {"drnn.diverge_residual": lowest, "drnn.diverge_steps": 1,
                   "fallback.holdoff": 0.01}
    params, loop = _loop(controller, compensator)
    trajectory, seen = _run(params, loop)
    assert loop.compensator.fallbacks >= 2   # and so relearnt after the first
    _assert_falls_back_and_relearns(params, loop.compensator, trajectory, seen)
    for name in ("y", "w", "u", "v", "compensation_error"):
        _assert_finite(trajectory[name], name)


def test_runaway_falls_back_to_pass_through_and_relearns():
    # A stuck actuator (v = 0 whatever u is) while w ramps: the residual runs away.
    p = node_parameters(None)["drnn_compensator"]
    drnn = {k[5:]: v for k, v in p.items() if k.startswith("drnn.")}
    inner = build.build_drnn({**p, "drnn.diverge_steps": 5})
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
    for key, value in initial.items():
        np.testing.assert_array_equal(supervised.state_dict()[key], value)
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
    after = supervised.state_dict()
    assert any(not np.array_equal(after[key], initial[key]) for key in initial)
