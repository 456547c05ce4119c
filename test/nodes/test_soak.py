"""Issue 5.6 (CI versions, 30 s) and 5.5 through bringup: the recorded loop runs without a
crash or memory growth, Ctrl-C (SIGINT to bringup) leaves a complete bag, and every step's
messages are in it (lock-step), every tick's plant outputs (real time). The 10-minute
soaks are benchmarks/soak.py."""

import importlib.util
from pathlib import Path

spec = importlib.util.spec_from_file_location(
    "soak", Path(__file__).resolve().parents[2] / "benchmarks" / "soak.py"
)
soak = importlib.util.module_from_spec(spec)
spec.loader.exec_module(soak)


def test_thirty_seconds_recorded_lockstep_loop(tmp_path):
    figures = soak.soak(0.5, "lockstep", tmp_path)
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


def test_thirty_seconds_recorded_realtime_loop(tmp_path):
    # Example 7.1 as shipped, with its tracking bound: the 10-minute soak of docs/benchmarks.md
    # stayed within it.
    bags = tmp_path / "bags"
    bags.mkdir()
    figures = soak.soak(0.5, "realtime", bags)
    assert not figures["crashed"] and figures["bringup_status"] == 0, figures["output_tail"]
    assert figures["bag_damage"] is None, figures["bag_damage"]
    assert not figures["halted_on_safe_state"], figures["output_tail"]
    steps = figures["steps"]
    # It ran (how punctually is the benchmarks' business: 97.5 % of 1 kHz in the 10-min soak).
    assert steps and steps > 0.5 * figures["loop_stats"]["wall_time_s"] * 1000, figures[
        "loop_stats"
    ]
    # What the plant published at each tick is all in the bag, however late the loop ran.
    counts = figures["bag_counts"]
    assert counts["/y"] >= steps and counts["/v"] == steps and counts["/u_applied"] == steps, (
        steps,
        counts,
    )
    assert (
        figures["stalls"]["stale_commands"] is not None and figures["stalls"]["stalls"] is not None
    )
    for name, p in figures["processes"].items():
        assert p["rss_growth_mb"] < 10.0, (name, figures["processes"])
