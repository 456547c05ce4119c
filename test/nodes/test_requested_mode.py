"""The timing mode read from a node's command line before rclpy.init(), as rcl will apply it."""

from hysteresis_control.nodes.base import requested_mode


def test_option_beats_file_and_default_is_lockstep(tmp_path):
    config = tmp_path / "rt.yaml"
    config.write_text("/**:\n  ros__parameters:\n    mode: realtime\n")
    assert requested_mode(["node"]) == "lockstep"
    assert requested_mode(["node", "--ros-args", "--params-file", str(config)]) == "realtime"
    assert requested_mode(["node", "--ros-args", "-p", "mode:=lockstep", "--params-file", str(config)]) == "lockstep"
    assert requested_mode(["node", "--ros-args", "--params-file", str(config), "-p", "ts:=0.001"]) == "realtime"
    assert requested_mode(["node", "--ros-args", "-p", "mode:=realtime"]) == "realtime"
