"""Chapter-7 reproduction: short runs with real bounds (the full runs are `reproduce`)."""

import json

import pytest

from hysteresis_control import build, params
from hysteresis_control.tools.reproduce.chapter7 import (
    ACYCLIC,
    EXAMPLES,
    overrides,
    plot_chapter7,
    run_case,
)


def test_run_case_is_the_config_file_that_simulate_runs():
    # The tuned DRNN variant changes nothing but the compensator kind the file already has.
    assert overrides("7.3") == {"compensator.kind": "drnn"}
    p = params.node_parameters(EXAMPLES["7.3"])
    assert p["drnn_compensator"]["compensator.kind"] == "drnn"
    a = run_case("7.3", periods=0.2, keep_trajectory=True)["trajectory"]
    b = build.build_loop(p).run(duration=0.2 * 2 * 3.141592653589793)
    assert (a["y"] == b["y"]).all()


def test_example_7_3_with_the_drnn_meets_the_target_after_one_period():
    r = run_case("7.3", "gnnc_tuned", "drnn", periods=1.6)
    assert r["diverged_at"] is None and r["fallbacks"] == 0
    assert r["tracking_max"] <= 1e-3
    json.dumps({k: v for k, v in r.items() if k != "trajectory"})  # JSON-able


def test_example_7_1_acyclic_runs_and_plots(tmp_path):
    r = run_case("7.1", "gnnc_tuned", "drnn", reference=ACYCLIC, periods=1.3, keep_trajectory=True)
    assert r["reference"] == "band_limited_random"
    assert r["tracking_max"] < 1e-3
    paths = plot_chapter7([r], tmp_path)
    assert len(paths) == 1 and paths[0].stat().st_size > 10_000


def test_unknown_variants_are_rejected():
    with pytest.raises(ValueError, match="controller"):
        run_case("7.1", "lqr", "none", periods=0.01)
    with pytest.raises(ValueError, match="compensator"):
        run_case("7.1", "pid", "magic", periods=0.01)
