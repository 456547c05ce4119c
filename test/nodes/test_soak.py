"""Issue 5.6 (CI version, 30 s) and 5.5 through bringup: the recorded lock-step loop runs
without a crash or memory growth, Ctrl-C (SIGINT to bringup) leaves a complete bag, and
every step's messages are in it. The 10-minute real-time soak is benchmarks/soak.py."""

import importlib.util
from pathlib import Path

spec = importlib.util.spec_from_file_location("soak", Path(__file__).resolve().parents[2] / "benchmarks" / "soak.py")
soak = importlib.util.module_from_spec(spec)
spec.loader.exec_module(soak)


def test_thirty_seconds_recorded_lockstep_loop(tmp_path):
    figures = soak.soak(0.5, "lockstep", tmp_path)
    assert not figures["crashed"] and figures["bringup_status"] == 0, figures["output_tail"]
    assert figures["bag_damage"] is None, figures["bag_damage"]
    assert figures["steps"] and figures["steps"] > 1000, figures["loop_stats"]
    assert figures["missed_steps"] == 0, (figures["loop_stats"], figures["bag_counts"])
    assert set(figures["processes"]) >= {"actuator_plant", "gnnc_controller", "drnn_compensator", "bag_recorder"}
    for name, p in figures["processes"].items():
        assert p["rss_growth_mb"] < 10.0, (name, figures["processes"])
