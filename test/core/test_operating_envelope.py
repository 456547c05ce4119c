"""The default loop away from the shipped operating point (issue 12's operating-envelope test).

The shipped configurations with the reference changed at start (amplitude, ω, kind) and live
(mid-run, as ``ros2 param set`` changes it on the controller node): the default compensator's
loop never diverges, never enters its safe state, falls back to pass-through at most once,
and tracks within 2× the gain-matched pass-through's loop (u = w / mean slope: the same loop
at the same gain without compensation), judged on the same samples.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from hysteresis_control import build, params
from hysteresis_control.core.actuator_baselines import mean_slope
from hysteresis_control.core.gain_matched import GainMatchedPassThrough

CONFIG = Path(__file__).parents[2] / "config"
DURATION, SETTLE = 20.0, 10.0


def _loop(config: str, changes: dict, gain_matched: bool):
    nodes = params.node_parameters(CONFIG / config)
    nodes["gnnc_controller"] = params.validate("gnnc_controller",
                                               {**nodes["gnnc_controller"], **changes})
    loop = build.build_loop(nodes)
    if gain_matched:
        loop.compensator = GainMatchedPassThrough(slope=mean_slope(loop.actuator))
    return loop, nodes


def _judge(loop, trajectory, after: float) -> float:
    assert trajectory.safe_state is None, trajectory.safe_state
    assert getattr(loop.compensator, "fallbacks", 0) <= 1
    error = trajectory["tracking_error"][trajectory["t"] >= after]
    assert np.all(np.isfinite(error))
    return float(np.max(np.abs(error)))


AT_START = [
    ("example_7_1.yaml", {"reference.amplitude": 1.4}),
    ("example_7_1.yaml", {"reference.omega": 1.5}),
    ("example_7_1.yaml", {"reference.kind": "smoothed_steps", "reference.levels": [-0.8, 0.8],
                          "reference.dwell": 3.0, "reference.rise": 1.5}),
    ("example_7_3.yaml", {"reference.omega": 0.5}),
    ("example_7_3.yaml", {"reference.amplitude": 0.5, "reference.offset": 0.5}),
    ("example_7_4.yaml", {"reference.kind": "chirp", "reference.f0": 0.02, "reference.f1": 0.2,
                          "reference.duration": 30.0}),
]


@pytest.mark.parametrize("config, changes", AT_START,
                         ids=[f"{c[:-5]}-{'-'.join(ch)}" for c, ch in AT_START])
def test_a_reference_changed_at_start_is_followed_as_well_as_without_compensation(config,
                                                                                   changes):
    figures = []
    for gain_matched in (False, True):
        loop, _ = _loop(config, changes, gain_matched)
        figures.append(_judge(loop, loop.run(duration=DURATION), SETTLE))
    default, uncompensated = figures
    assert default <= 2.0 * uncompensated, figures


# within the running lattice (beyond it the node refuses the change: test_safety)
LIVE = [
    ("example_7_1.yaml", "reference.amplitude", 1.1),
    ("example_7_1.yaml", "reference.omega", 1.1),
    ("example_7_3.yaml", "reference.amplitude", 0.6),
]


@pytest.mark.parametrize("config, name, value", LIVE, ids=[f"{c[:-5]}-{n}" for c, n, _ in LIVE])
def test_a_live_reference_change_is_followed_as_well_as_without_compensation(config, name,
                                                                              value):
    figures = []
    for gain_matched in (False, True):
        loop, nodes = _loop(config, {}, gain_matched)
        loop.run(duration=SETTLE)
        live = {**nodes["gnnc_controller"], name: value}
        # what the controller node does on a live change: refused if it leaves the lattice
        build.fit_reference({**live, "gnnc.region_nodes":
                             loop.controller.lattice.region_nodes}, live=True)
        loop.reference = build.retune_reference(loop.reference, live, loop.k * loop.ts)
        trajectory = loop.run(duration=DURATION - SETTLE)
        figures.append(_judge(loop, trajectory, SETTLE + nodes["gnnc_controller"]
                              ["reference.fade_in"] + 3.0))
    default, uncompensated = figures
    assert default <= 2.0 * uncompensated, figures
    assert math.isfinite(default)
