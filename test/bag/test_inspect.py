"""``inspect``: summary, metrics against numpy on the written arrays, JSON, plots, exit codes."""

import json

import numpy as np
import pytest

from hysteresis_control.bag.inspect import inspect_bag
from hysteresis_control.bag.loop_metrics import dominant_period
from hysteresis_control.bag.writer import write_trajectory
from hysteresis_control.cli import main

TS = 1e-3


def inspect(*argv):
    """Exit status of ``hysteresis-control inspect ARGV``."""
    return main(["inspect", *(str(a) for a in argv)])


@pytest.fixture(scope="module")
def sine_bag(tmp_path_factory):
    """2 s of a 0.5 s-period loop where v lags w; u missing its last 10 samples."""
    t = np.arange(2000) * TS
    ref = np.sin(2 * np.pi * t / 0.5)
    y = ref + 0.1 * np.exp(-t / 0.05) + 0.01 * np.cos(7 * t)
    trajectory = {"reference": ref, "y": y, "w": ref, "v": 0.9 * ref, "u": 1.1 * ref}
    bag = write_trajectory(tmp_path_factory.mktemp("inspect") / "run", trajectory, TS,
                           {"mode": "lock-step"})
    return bag, trajectory


def test_metrics_after_one_reference_period(sine_bag):
    bag, tr = sine_bag
    report = inspect_bag(bag)
    metrics = report["metrics"]
    assert metrics["settle_s"] == pytest.approx(0.5)
    tail = (tr["y"] - tr["reference"])[500:]
    assert metrics["tracking_error"]["rms"] == pytest.approx(np.sqrt(np.mean(tail**2)), rel=1e-12)
    assert metrics["tracking_error"]["max_abs"] == pytest.approx(np.abs(tail).max(), rel=1e-12)
    assert metrics["compensation_error"]["max_abs"] == pytest.approx(0.1, rel=1e-9)
    assert metrics["steps"] == 2000 and set(metrics["missed_steps"].values()) == {0}
    y = report["summary"]["topics"]["/y"]
    assert y["count"] == 2000 and y["rate_hz"] == pytest.approx(1000) and y["gaps"] == 0
    assert report["ts"] == TS and report["damage"] is None


def test_settle_option_and_json_output(sine_bag, capsys):
    bag, tr = sine_bag
    assert inspect(bag, "--json", "--settle", "1.5") == 0
    report = json.loads(capsys.readouterr().out)
    tail = (tr["y"] - tr["reference"])[1500:]
    assert report["metrics"]["tracking_error"]["samples"] == len(tail)
    rms = np.sqrt(np.mean(tail**2))
    assert report["metrics"]["tracking_error"]["rms"] == pytest.approx(rms, rel=1e-12)


def test_plots_are_pngs_and_missing_weights_are_skipped(sine_bag, tmp_path, capsys):
    bag, _ = sine_bag
    assert inspect(bag, "--plot", tmp_path / "fig") == 0
    out = capsys.readouterr().out
    for name in ("tracking", "hysteresis_loop", "compensated_loop"):
        assert (tmp_path / "fig" / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "weights: skipped" in out


def test_weights_topic_is_plotted(tmp_path):
    t = np.arange(200) * TS
    bag = write_trajectory(tmp_path / "w", {"drnn_weights": np.tanh(t), "y": t}, TS, {})
    report = inspect_bag(bag, plot_dir=tmp_path / "fig")
    assert report["plots"]["weights"].endswith("weights.png")
    assert report["plots"]["tracking"].startswith("skipped")


def test_missed_steps_counted_against_the_clock(tmp_path):
    # A lock-step bag whose u lost 7 samples: the clock still counts every step.
    bag = write_trajectory(tmp_path / "b", {"y": np.zeros(100), "u": np.zeros(100)}, TS, {})
    from hysteresis_control.bag.loop_metrics import loop_metrics
    from hysteresis_control.bag.reader import read_bag

    contents = read_bag(bag)
    u = contents.topics["/u"]
    contents.topics["/u"] = type(u)(u.name, u.msgtype, u.offered_qos, u.log_time_ns[:93],
                                    u.sequence[:93], u.values[:93], None)
    assert loop_metrics(contents, TS, 0.0)["missed_steps"] == {"/y": 0, "/u": 7}


def test_dominant_period():
    t = np.arange(4000) * TS
    assert dominant_period(np.sin(2 * np.pi * t / 0.8), TS) == pytest.approx(0.8)
    assert dominant_period(np.ones(10), TS) is None


@pytest.mark.parametrize("content", [None, b"not a bag at all"])
def test_not_a_bag_exits_2_naming_the_file(tmp_path, capsys, content):
    path = tmp_path / "thing.mcap"
    if content is not None:
        path.write_bytes(content)
    assert inspect(path) == 2
    err = capsys.readouterr().err
    assert "thing.mcap" in err and ("no such file" in err or "not an MCAP file" in err)
