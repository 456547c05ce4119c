"""check_command_line returns the timing mode a node's command line asks for, as rcl will apply it."""

from hysteresis_control.nodes.base import check_command_line


def test_option_beats_file_and_default_is_lockstep(tmp_path):
    config = tmp_path / "rt.yaml"
    config.write_text("/**:\n  ros__parameters:\n    mode: realtime\n")
    assert check_command_line(["node"]) == "lockstep"
    assert check_command_line(["node", "--ros-args", "--params-file", str(config)]) == "realtime"
    assert check_command_line(["node", "--ros-args", "-p", "mode:=lockstep", "--params-file", str(config)]) == "lockstep"
    assert check_command_line(["node", "--ros-args", "--params-file", str(config), "-p", "ts:=0.001"]) == "realtime"
    assert check_command_line(["node", "--ros-args", "-p", "mode:=realtime"]) == "realtime"
