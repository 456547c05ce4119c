"""Issue 4.4, identify from data: the Table 4.1 experiment run on the real parts — an
excitation bag replayed into a lock-step ``actuator_plant`` while ``bag_recorder`` records —
and ``identify`` on the recorded bag reaches the Table 4.1 target."""

import json
import os
import select
import subprocess
import sys
import time

import numpy as np
import pytest

from hysteresis_control.bag.loop_metrics import signal
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.writer import write_trajectory
from hysteresis_control.cli import main as cli
from hysteresis_control.core.hysteresis import DuhemHysteresis
from hysteresis_control.tools.excite import excitation
from loop_harness import start, stop

TS = 1e-3


def _read_until(proc: subprocess.Popen, text: str, timeout: float) -> str:
    """What ``proc`` printed up to and including ``text`` (its stdout is a pipe)."""
    seen, deadline, fd = "", time.monotonic() + timeout, proc.stdout.fileno()
    while text not in seen and time.monotonic() < deadline and proc.poll() is None:
        if select.select([fd], [], [], 0.1)[0]:
            seen += os.read(fd, 65536).decode(errors="replace")
    assert text in seen, seen
    return seen


def test_identify_on_a_recorded_excitation_reaches_table_4_1(tmp_path, capsys):
    u = excitation("sine", amplitude=2.0, ts=TS, periods=3)   # 18 850 samples of 2 sin(k·ts)
    excite_bag = write_trajectory(
        tmp_path / "excitation", {"u": u}, TS, {"experiment": "excitation"}
    )
    recorder = start(
        "bag_recorder", "-p", f"output_dir:={tmp_path}", "-p", "run_name:=identification"
    )
    # The recorder stands in for the loop peers; the plant ends itself after the last command.
    plant = start(
        "actuator_plant",
        "-p",
        "mode:=lockstep",
        "-p",
        "start_delay:=0.0",
        "-p",
        f"duration:={len(u) * TS}",
        "-p",
        "lockstep_timeout:=60.0",
        "-p",
        "peers.controller:=bag_recorder",
        "-p",
        "peers.compensator:=bag_recorder",
    )
    try:
        # Commands reach a lock-step plant's step only once it is running.
        started = _read_until(plant, "loop starting", 60)
        play = subprocess.run(
            [
                sys.executable,
                "-m",
                "hysteresis_control.cli",
                "play",
                str(excite_bag),
                "--topics",
                "u",
                "--no-clock",
                "--rate",
                "2",
                "--wait",
                "30",
                "--subscribers",
                "2",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert play.returncode == 0, play.stderr
        try:
            finished = plant.wait(timeout=60) == 0
        except subprocess.TimeoutExpired:
            finished = False
    finally:
        outputs = stop(plant, recorder)
    assert finished, started + outputs[0] + play.stdout
    assert json.loads(play.stdout.strip().splitlines()[-1])["messages"] == len(u)

    bag = read_bag(tmp_path / "identification")
    # Every command became one step, and v is the thesis's Duhem model (4.2) of it.
    np.testing.assert_array_equal(signal(bag, "u"), u)
    np.testing.assert_array_equal(signal(bag, "v"), DuhemHysteresis(1.0, 3.1635, 0.345).run(u))
    capsys.readouterr()
    assert (
        cli(
            [
                "identify",
                str(tmp_path / "identification"),
                "--json",
                "--out",
                str(tmp_path / "w.json"),
            ]
        )
        == 0
    )
    report = json.loads(capsys.readouterr().out)
    assert report["samples"] == len(u)
    assert report["metric_window_s"] == pytest.approx(
        [len(u) * TS - 2 * np.pi, len(u) * TS], abs=2e-3
    )
    assert report["identifier_max_error_percent"] <= report["table_4_1_target_percent"] == 0.05, (
        report
    )
    assert (tmp_path / "w.json").exists()
