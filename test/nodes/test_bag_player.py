"""The player as a real process: a subscriber here receives exactly the recorded sequence."""

import json
import os
import shutil
import subprocess
import sys
import threading

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from bag_ros_helpers import ros_env, start_context
from hysteresis_control.bag.writer import write_trajectory

STEPS = 300


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    rng = np.random.default_rng(3)
    trajectory = {"y": rng.normal(size=STEPS), "u": rng.normal(size=STEPS)}
    path = write_trajectory(tmp_path_factory.mktemp("play") / "run", trajectory, 1e-3, {})
    return path, trajectory


class Listener:
    """Subscribes in a background executor and keeps what arrives."""

    def __init__(self, topics):
        self.context = start_context()
        self.node = Node("test_listener", context=self.context)
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.received = {t: [] for t in topics}
        for topic, msgtype in topics.items():
            self.node.create_subscription(msgtype, topic, self.received[topic].append, qos)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
        self.thread.join(timeout=5)


def replay(bag_path, *params):
    command = [sys.executable, "-m", "hysteresis_control.nodes.bag_player", "--ros-args",
               "-p", f"bag:={bag_path}", "-p", "wait_for_subscribers:=20.0",
               *sum((["-p", p] for p in params), [])]
    done = subprocess.run(command, env=ros_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("rate, priority", [("0.0", 0), ("1.0", 0), ("1.0", 10)],
                         ids=["fast", "x1", "x1-fifo"])
def test_replay_reproduces_the_recorded_sequence(bag, rate, priority):
    path, trajectory = bag
    listener = Listener({"/y": Float64, "/renamed_u": Float64, "/clock": Clock})
    try:
        stats = replay(path, f"rate:={rate}", "topics:=['y','u']", "remap:=['u:=renamed_u']",
                       f"realtime_priority:={priority}")
        deadline = threading.Event()
        for _ in range(100):
            if len(listener.received["/renamed_u"]) == STEPS:
                break
            deadline.wait(0.05)
    finally:
        listener.close()
    assert [m.data for m in listener.received["/y"]] == trajectory["y"].tolist()
    assert [m.data for m in listener.received["/renamed_u"]] == trajectory["u"].tolist()
    clock = [m.clock.sec * 10**9 + m.clock.nanosec for m in listener.received["/clock"]]
    assert clock == [k * 1_000_000 for k in range(STEPS)]
    assert stats["messages"] == 3 * STEPS
    if rate == "1.0":
        # Paced: no message before its due time, so the replay lasts at least the bag's span
        # (299 ms; unpaced it takes a few). How late it ran is bench_bag.py's replay figure.
        assert stats["wall_s"] >= 0.2989, stats


@pytest.mark.skipif(shutil.which("setpriv") is None or os.geteuid() != 0,
                    reason="needs root and setpriv to take CAP_SYS_NICE away")
def test_default_priority_refused_warns_and_replays_at_normal_scheduling(bag):
    # SCHED_FIFO 10 is the default; without CAP_SYS_NICE (and RLIMIT_RTPRIO 0) it is refused.
    command = ["setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice", "--",
               sys.executable, "-m", "hysteresis_control.nodes.bag_player", "--ros-args",
               "-p", f"bag:={bag[0]}", "-p", "rate:=1.0"]
    done = subprocess.run(command, env=ros_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "SCHED_FIFO 10 not granted" in done.stderr
    replayed = json.loads(done.stdout.strip().splitlines()[-1])["messages"]
    assert replayed == 3 * STEPS + 1  # + /run_info


@pytest.mark.parametrize("setting, reason", [
    ("realtime_priority:=100", ("'realtime_priority'", "allows [0, 99]")),
    ("rate:=fast", ("error:", "'rate'")),
], ids=["out of range", "wrongly typed"])
def test_bad_parameter_exits_2_naming_it(bag, setting, reason):
    command = [sys.executable, "-m", "hysteresis_control.nodes.bag_player", "--ros-args",
               "-p", f"bag:={bag[0]}", "-p", setting]
    done = subprocess.run(command, env=ros_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert all(text in done.stderr for text in reason), done.stderr
    assert "Traceback" not in done.stderr, done.stderr


def test_unusable_bag_exits_2_with_the_reason(tmp_path):
    command = [sys.executable, "-m", "hysteresis_control.nodes.bag_player", "--ros-args",
               "-p", f"bag:={tmp_path / 'missing'}"]
    done = subprocess.run(command, env=ros_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "missing: no such file or directory" in done.stderr
