"""Chapter-7 reproduction: short runs with real bounds (the full runs are `reproduce`)."""

import json
import math

import numpy as np
import pytest

from hysteresis_control.core.references import Sine
from hysteresis_control.tools.reproduce.chapter7 import FadeIn, plot_chapter7, run_case


def test_fade_in_starts_at_rest_and_ends_on_the_reference():
    ref = FadeIn(Sine(), duration=2.0)
    t = np.array([0.0, 1e-3, 2e-3, 2.0, 3.0])
    x = ref.value(t)
    assert x[0] == 0.0
    # x_d ~ 10 (t/T)³ sin t near 0: the first samples are O(ts⁴), no velocity step.
    assert abs(x[1]) < 1e-11 and abs(x[2]) < 1e-10
    np.testing.assert_allclose(x[3:], np.sin(t[3:]))
    assert ref.period == pytest.approx(2.0 * math.pi)


def test_example_7_3_with_exact_inverse_meets_the_target_after_one_period():
    r = run_case("7.3", "gnnc_tuned", "exact_inverse", periods=1.6)
    assert r["diverged_at"] is None
    assert r["tracking_max"] <= 1e-3
    json.dumps({k: v for k, v in r.items() if k != "trajectory"})  # JSON-able


def test_example_7_1_runs_and_plots(tmp_path):
    r = run_case("7.1", "gnnc_tuned", "exact_inverse", periods=1.3, keep_trajectory=True)
    # Transient still learning in the second period; bounded well under the thesis's 0.005.
    assert r["tracking_max"] < 5e-3
    paths = plot_chapter7([r], tmp_path)
    assert len(paths) == 1 and paths[0].stat().st_size > 10_000


def test_unknown_controller_is_rejected():
    with pytest.raises(ValueError, match="controller"):
        run_case("7.1", "lqr", "none", periods=0.01)
