"""bringup + recorder: a lock-step bag holds every step of every loop topic, equal to the
simulation and stamped as ``simulate --bag`` stamps, with both cores loaded by other
processes; a recorder killed mid-run is replaced and the run goes on into a split bag."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hysteresis_control import build
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.repair import repair_bag
from hysteresis_control.bag.verify import anyreader_counts, indexed_mcap_counts
from hysteresis_control.params import node_parameters
from hysteresis_control.topics import AFTER_THE_STEP

ROOT = Path(__file__).resolve().parents[2]

LOOP = ("reference", "y", "w", "u", "v", "tracking_error", "compensation_error", "sliding_surface",
        "modulation")
CONFIG = ROOT / "config" / "example_7_2.yaml"


@pytest.fixture
def loaded_cores():
    """Two processes spinning on the CPU for as long as the test runs (the machine has two
    cores)."""
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    yield
    for spinner in spinners:
        spinner.kill()
        spinner.wait()


def bringup(tmp_path: Path, steps: int, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "hysteresis_control",
            "bringup",
            "--config",
            str(CONFIG),
            "--duration",
            str(steps * 1e-3),
            "--bag-dir",
            str(tmp_path),
            "--run-name",
            "run",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
        env=dict(os.environ),
    )


def test_lockstep_bag_under_load_has_the_simulators_values_and_stamps(tmp_path, loaded_cores):
    steps = 1500
    process = bringup(tmp_path, steps)
    out, err = process.communicate(timeout=300)
    assert process.returncode == 0, out + err
    assert "== loop summary ==" in out
    bag = read_bag(tmp_path / "run")
    assert bag.damage is None
    expected = build.build_loop(node_parameters(CONFIG)).run(steps=steps)
    simulated = tmp_path / "simulated"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "hysteresis_control",
            "simulate",
            "--config",
            str(CONFIG),
            "--duration",
            str(steps * 1e-3),
            "--bag",
            str(simulated),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    simulated_bag = read_bag(simulated)
    wrong = {}
    for name in LOOP:
        topic = bag.topics["/" + name]
        assert topic.count == steps, name
        np.testing.assert_array_equal(topic.values, expected[name], err_msg=name)
        stamps = topic.log_time_ns
        # Step k at k·ts; v(k) and the residual, published after the step, at (k + 1)·ts.
        step = np.arange(steps) + (name in AFTER_THE_STEP)
        wrong[name] = int(np.count_nonzero(stamps != step * 1_000_000))
        np.testing.assert_array_equal(
            stamps, simulated_bag.topics["/" + name].log_time_ns, err_msg=name
        )
    assert wrong == {name: 0 for name in LOOP}
    assert bag.topics["/clock"].count == steps
    info = bag.run_info
    assert info["mode"] == "lockstep" and info["parameters"]["gnnc_controller"]["gnnc.k_d"] > 0


def _recorder_pid(parent: int) -> int | None:
    """The bag_recorder child of a bringup process, from /proc."""
    for entry in Path("/proc").iterdir():
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            cmdline = (entry / "cmdline").read_bytes()
        except (OSError, ValueError, IndexError):
            continue
        if ppid == parent and b"hysteresis_control.nodes.bag_recorder" in cmdline:
            return int(entry.name)
    return None


def kill_recorder_mid_run(process: subprocess.Popen, bag: Path) -> tuple[str, str]:
    """SIGKILL bringup's recorder once its first chunks are on disk (~0.5 s of the loop each),
    then wait for bringup to end; its stdout and stderr."""
    try:
        deadline = time.monotonic() + 120
        while (
            time.monotonic() < deadline
            and sum(p.stat().st_size for p in bag.glob("*.mcap")) < 20_000
        ):
            time.sleep(0.1)
        pid = _recorder_pid(process.pid)
        assert pid is not None
        os.kill(pid, signal.SIGKILL)
        return process.communicate(timeout=300)
    finally:
        if process.poll() is None:
            process.kill()


def test_a_killed_recorder_is_replaced_and_the_loop_runs_on_into_a_split_bag(tmp_path):
    steps = 30000  # long enough for a new recorder to start on a loaded machine
    first = tmp_path / "run"
    process = bringup(tmp_path, steps)
    out, err = kill_recorder_mid_run(process, first)
    assert process.returncode == 0 and "exited early" not in err, out + err
    assert "recording continues in" in err and "run_1" in err, out + err
    killed, split = read_bag(first), read_bag(tmp_path / "run_1")
    assert killed.damage is not None and split.damage is None
    repaired = repair_bag(first).output  # the killed part, made whole for outside readers
    # The outside readers count the messages they iterate: a topic the recorder had announced
    # but not yet written a message of (loop_stats, once a second) is not among theirs.
    counts = {name: topic.count for name, topic in killed.topics.items() if topic.count}
    assert anyreader_counts(repaired) == indexed_mcap_counts(repaired) == counts
    assert split.run_info["split"] == {"run": "run", "part": 1}
    expected = build.build_loop(node_parameters(CONFIG)).run(steps=steps)
    for name in ("y", "u", "w"):
        before, after = killed.topics["/" + name], split.topics["/" + name]
        assert 0 < before.count and 0 < after.count and before.count + after.count < steps, name
        # The split holds the run's last steps, at their own stamps and with their values.
        k = after.log_time_ns // 1_000_000
        assert k[-1] == steps - 1 and np.all(np.diff(k) == 1), name
        np.testing.assert_array_equal(after.values, expected[name][k], err_msg=name)


def test_on_recorder_exit_stop_ends_the_run(tmp_path):
    process = bringup(tmp_path, 20000, "--on-recorder-exit", "stop")
    out, err = kill_recorder_mid_run(process, tmp_path / "run")
    assert process.returncode == 1, out + err
    assert "bag_recorder exited early" in err and not (tmp_path / "run_1").exists()
