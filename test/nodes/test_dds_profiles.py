"""The Fast DDS XML profiles the nodes load: accepted by Fast DDS, and never over the user's."""

import subprocess
import sys

import pytest

from bag_ros_helpers import ros_env
from hysteresis_control.nodes.dds_profiles import (
    LOOP_HEARTBEAT_MS,
    REPLAY_HEARTBEAT_MS,
    heartbeat_environment,
    slow_acknack_environment,
)

ENVIRONMENTS = [
    pytest.param(lambda: heartbeat_environment(LOOP_HEARTBEAT_MS), id="loop heartbeat"),
    pytest.param(lambda: heartbeat_environment(REPLAY_HEARTBEAT_MS), id="replay heartbeat"),
    pytest.param(slow_acknack_environment, id="slow acknack"),
]

# A participant with a reader and a writer, created under the profile the environment names.
_PARTICIPANT = """
import rclpy
from std_msgs.msg import Float64
rclpy.init()
node = rclpy.create_node("profile_probe")
node.create_subscription(Float64, "probe", lambda m: None, 10)
node.create_publisher(Float64, "probe", 10)
node.destroy_node()
rclpy.shutdown()
print("ok")
"""


@pytest.mark.parametrize("environment", ENVIRONMENTS)
def test_fast_dds_loads_the_profile_without_complaint(environment, monkeypatch):
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    env = ros_env()
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    env.update(environment())
    done = subprocess.run(
        [sys.executable, "-c", _PARTICIPANT], env=env, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
    # Fast DDS reports a profile it cannot parse on stderr and goes on with its defaults.
    assert "XML" not in done.stderr and "rror" not in done.stderr, done.stderr


@pytest.mark.parametrize("environment", ENVIRONMENTS)
def test_a_profile_file_of_the_user_is_kept(environment, monkeypatch):
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/etc/user_profile.xml")
    assert environment() == {}
