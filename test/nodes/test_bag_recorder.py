"""The recorder as a real process: every published message in the bag after SIGINT/SIGTERM;
after SIGKILL the reader recovers a prefix and reports the loss."""

import signal
import subprocess
import sys
import time

import pytest
import rclpy
from rosbags.rosbag2 import Reader

from hysteresis_control.bag.inspect import inspect_bag
from hysteresis_control.bag.reader import read_bag

from bag_ros_helpers import CountingPublisher, ros_env, start_context

TOPICS = ["y", "u", "tracking_error"]


@pytest.fixture
def ros_context():
    context = start_context()
    yield context
    rclpy.shutdown(context=context)


def start_recorder(tmp_path, run_name, env):
    command = [
        sys.executable, "-m", "hysteresis_control.nodes.bag_recorder", "--ros-args",
        "-p", f"output_dir:={tmp_path}", "-p", f"run_name:={run_name}",
        "-p", f"topics:=[{','.join(repr(t) for t in TOPICS)}]",  # quoted: YAML reads a bare y as true
        "-p", "metadata_json:='{\"mode\": \"real-time\"}'",  # quoted: a JSON object is YAML too
    ]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(process, signum, timeout=20.0):
    process.send_signal(signum)
    try:
        output, _ = process.communicate(timeout=timeout)
    finally:
        process.kill()
    return process.returncode, output


def record(tmp_path, ros_context, signum, steps, env):
    process = start_recorder(tmp_path, "run", env)
    publisher = CountingPublisher(ros_context, TOPICS)
    try:
        publisher.wait_for_subscribers()
        publisher.publish(steps, period=0.0005)
        publisher.wait_for_acks()
        if signum == signal.SIGKILL:
            time.sleep(1.5)  # let the recorder write what it has taken, then kill it mid-chunk
        rc, output = stop(process, signum)
    finally:
        publisher.close()
        if process.poll() is None:
            process.kill()
    return publisher.sent, rc, output


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_clean_stop_keeps_every_message(tmp_path, ros_context, signum):
    sent, rc, output = record(tmp_path, ros_context, signum, 400, ros_env())
    assert rc == 0, output
    bag = read_bag(tmp_path / "run")
    assert bag.damage is None
    for topic in TOPICS:
        assert bag.topics["/" + topic].values.tolist() == sent[topic]
    assert bag.run_info["mode"] == "real-time"
    with Reader(tmp_path / "run") as reader:  # independent reader: metadata.yaml counts
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert {t: counts["/" + t] for t in TOPICS} == {t: 400 for t in TOPICS}


def test_sigkill_recovers_a_prefix_and_reports_the_loss(tmp_path, ros_context):
    sent, rc, _ = record(tmp_path, ros_context, signal.SIGKILL, 12000, ros_env(tmp_path))
    assert rc == -signal.SIGKILL
    assert not (tmp_path / "run" / "metadata.yaml").exists()
    bag = read_bag(tmp_path / "run")
    recovered = {t: bag.topics["/" + t].values.tolist() for t in TOPICS}
    assert all(0 < len(recovered[t]) < len(sent[t]) for t in TOPICS)
    assert all(recovered[t] == sent[t][: len(recovered[t])] for t in TOPICS)
    report = inspect_bag(tmp_path / "run")
    problems = " ".join(report["damage"]["problems"])
    assert "metadata.yaml missing" in problems and "without MCAP summary/footer" in problems
    assert report["summary"]["topics"]["/y"]["count"] == len(recovered["y"])
