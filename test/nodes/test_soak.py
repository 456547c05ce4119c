"""Issue 5.6 (CI versions, 30 s) and 5.5 through bringup: the recorded loop runs without a
crash or memory growth, Ctrl-C (SIGINT to bringup) leaves a complete bag, and every step's
messages are in it (lock-step), every tick's plant outputs (real time). The 10-minute
soaks are benchmarks/soak.py."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from hysteresis_control import build
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.params import node_parameters

spec = importlib.util.spec_from_file_location(
    "soak", Path(__file__).resolve().parents[2] / "benchmarks" / "soak.py"
)
soak = importlib.util.module_from_spec(spec)
spec.loader.exec_module(soak)


CONFIG = Path(__file__).resolve().parents[2] / "config" / "example_7_1.yaml"   # soak's default


def test_thirty_seconds_recorded_lockstep_loop(tmp_path):
    figures = soak.soak(0.5, "lockstep", tmp_path, config=str(CONFIG))
    assert not figures["crashed"] and figures["bringup_status"] == 0, figures["output_tail"]
    assert figures["bag_damage"] is None, figures["bag_damage"]
    assert figures["steps"] and figures["steps"] > 1000, figures["loop_stats"]
    assert figures["missed_steps"] == 0, (figures["loop_stats"], figures["bag_counts"])
    assert set(figures["processes"]) >= {
        "actuator_plant",
        "gnnc_controller",
        "drnn_compensator",
        "bag_recorder",
    }
    for name, p in figures["processes"].items():
        assert p["rss_growth_mb"] < 10.0, (name, figures["processes"])
    # Lock-step is deterministic: the recorded loop is the in-process simulation's, bit for
    # bit, and so are the tracking and compensation figures soak computes from the bag.
    bag = read_bag(tmp_path / "soak")
    recorded = {n: bag.topics["/" + n].values
                for n in ("y", "w", "u", "v", "tracking_error", "compensation_error")}
    steps = max(map(len, recorded.values()))   # y(k+1) of the last step may be in it too
    expected = build.build_loop(node_parameters(CONFIG)).run(steps=steps)
    for name, values in recorded.items():
        np.testing.assert_array_equal(values, expected[name][: len(values)], err_msg=name)
    metrics = figures["loop_metrics"]
    start = round(metrics["settle_s"] / 1e-3)
    for name in ("tracking_error", "compensation_error"):
        simulated = expected[name][start: start + metrics[name]["samples"]]
        assert metrics[name]["samples"] >= figures["steps"] - start - 1, (name, metrics)
        assert metrics[name]["max_abs"] == np.max(np.abs(simulated)), (name, metrics)
        assert metrics[name]["rms"] == pytest.approx(np.sqrt(np.mean(simulated**2)), rel=1e-12)
    assert figures["max_abs_tracking_error_whole_run"] == np.max(
        np.abs(expected["tracking_error"][: len(bag.topics["/tracking_error"].values)]))
    assert not figures["safe_state_logged"], figures["output_tail"]


def test_thirty_seconds_recorded_realtime_loop(tmp_path):
    # Example 7.1 as shipped, with its tracking bound. Its plant is open-loop unstable, and on a
    # 2-core VM a stall can throw it out of the bound (docs/realtime.md): the target is that it
    # stays within the bound or ends in the reported safe state, caught there, never run away.
    bags = tmp_path / "bags"
    bags.mkdir()
    figures = soak.soak(0.5, "realtime", bags)
    assert not figures["crashed"] and figures["bringup_status"] == 0, figures["output_tail"]
    assert figures["bag_damage"] is None, figures["bag_damage"]
    steps = figures["steps"]
    # It ran; how punctually (steps against 1 kHz of wall time, the stalls) is soak.py's figure.
    assert steps and steps > 1000, figures["loop_stats"]
    # What the plant published at each tick is all in the bag, however late the loop ran.
    counts = figures["bag_counts"]
    assert counts["/y"] >= steps and counts["/v"] == steps and counts["/u_applied"] == steps, (
        steps,
        counts,
    )
    assert (
        figures["stalls"]["stale_commands"] is not None and figures["stalls"]["stalls"] is not None
    )
    # The bag, a second reader of what the plant's safety watch saw (the bound: 5 % of the
    # reference's range 2): within it over the whole run and no safe state; or the safe state
    # logged and the plant halted at the step |y − x_d| crossed it (the bag ends there).
    bound = 0.05 * 2.0
    worst = figures["max_abs_tracking_error_whole_run"]
    assert figures["loop_metrics"]["tracking_error"]["samples"] > 1000, figures["loop_metrics"]
    if figures["halted_on_safe_state"]:
        assert figures["safe_state_logged"], figures["output_tail"]
        assert bound < worst <= 1.5 * bound, figures["loop_metrics"]
    else:
        assert worst <= bound, figures["loop_metrics"]
        assert not figures["safe_state_logged"], figures["output_tail"]
    for name, p in figures["processes"].items():
        assert p["rss_growth_mb"] < 10.0, (name, figures["processes"])
