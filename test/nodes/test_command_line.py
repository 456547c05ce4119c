"""check_command_line returns the timing mode a node's command line asks for, as rcl will apply it;
--help before the ROS arguments explains the executable instead of starting it."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hysteresis_control.nodes.base import check_command_line
from hysteresis_control.nodes.usage import help_requested


def test_option_beats_file_and_default_is_lockstep(tmp_path):
    config = tmp_path / "rt.yaml"
    config.write_text("/**:\n  ros__parameters:\n    mode: realtime\n")
    assert check_command_line(["node"]) == "lockstep"
    assert check_command_line(["node", "--ros-args", "--params-file", str(config)]) == "realtime"
    assert (
        check_command_line(
            ["node", "--ros-args", "-p", "mode:=lockstep", "--params-file", str(config)]
        )
        == "lockstep"
    )
    assert (
        check_command_line(["node", "--ros-args", "--params-file", str(config), "-p", "ts:=0.001"])
        == "realtime"
    )
    assert check_command_line(["node", "--ros-args", "-p", "mode:=realtime"]) == "realtime"


def test_help_counts_only_before_ros_arguments():
    assert help_requested(["actuator_plant", "--help"]) and help_requested(
        ["actuator_plant", "-h", "--ros-args"]
    )
    assert not help_requested(["actuator_plant"])
    assert not help_requested(
        ["actuator_plant", "--ros-args", "-p", "reference.kind:=-h"]
    )  # a value, ROS's


@pytest.mark.parametrize(
    "module, shows",
    [
        ("actuator_plant", "| `actuator.model` |"),
        ("gnnc_controller", "| `gnnc.k_d` |"),
        ("drnn_compensator", "| `compensator.kind` |"),
        ("drnn_identifier", "| `identifier.mu` |"),
        ("composed", "#### `drnn_compensator`"),
        ("bag_recorder", "batch_scheduling"),
        ("bag_player", "realtime_priority"),
    ],
)
def test_every_executable_explains_itself_on_help_and_starts_nothing(tmp_path, module, shows):
    done = subprocess.run(
        [sys.executable, "-m", f"hysteresis_control.nodes.{module}", "--help"],
        cwd=tmp_path,
        env=dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2])),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("usage: ros2 run hysteresis_control ") and shows in done.stdout
    assert list(tmp_path.iterdir()) == []  # the recorder began no bag
