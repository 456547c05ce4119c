"""bringup + recorder: a lock-step bag holds every step of every loop topic, as simulated."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from hysteresis_control import build
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.writer import write_trajectory
from hysteresis_control.params import node_parameters

ROOT = Path(__file__).resolve().parents[2]
LOOP = (
    "reference",
    "y",
    "w",
    "u",
    "v",
    "tracking_error",
    "compensation_error",
    "sliding_surface",
    "modulation",
)


def test_lockstep_bag_is_complete_and_equals_the_simulator(tmp_path):
    config, steps = ROOT / "config" / "example_7_2.yaml", 1500
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "hysteresis_control",
            "bringup",
            "--config",
            str(config),
            "--duration",
            str(steps * 1e-3),
            "--bag-dir",
            str(tmp_path),
            "--run-name",
            "run",
        ],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=tmp_path,
        env=dict(os.environ),
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "== loop summary ==" in done.stdout
    bag = read_bag(tmp_path / "run")
    assert bag.damage is None
    expected = build.build_loop(node_parameters(config)).run(steps=steps)
    counts = {t.name: t.count for t in bag.topics.values()}
    for name in LOOP:
        assert counts["/" + name] == steps, name
        np.testing.assert_array_equal(bag.topics["/" + name].values, expected[name], err_msg=name)
    assert counts["/clock"] == steps
    # Stamped by /clock at publication, exactly as the simulator stamps them.
    simulated = read_bag(write_trajectory(tmp_path / "simulated", expected, 1e-3, {}))
    for name in LOOP:
        np.testing.assert_array_equal(
            bag.topics["/" + name].log_time_ns,
            simulated.topics["/" + name].log_time_ns,
            err_msg=name,
        )
    k = np.arange(steps) * 1_000_000
    np.testing.assert_array_equal(simulated.topics["/u"].log_time_ns, k)
    np.testing.assert_array_equal(
        simulated.topics["/v"].log_time_ns, np.minimum(k + 1_000_000, k[-1])
    )
    info = bag.run_info
    assert info["mode"] == "lockstep" and info["parameters"]["gnnc_controller"]["gnnc.k_d"] > 0
