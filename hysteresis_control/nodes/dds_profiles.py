"""Fast DDS XML profiles of a node's process: writer heartbeats and reader acknowledgements.

The loop's QoS is in :mod:`hysteresis_control.topics`; this module tunes how Fast DDS keeps
it, per process, through ``FASTRTPS_DEFAULT_PROFILES_FILE`` (set before ``rclpy.init()``).

Transport: local traffic goes over Fast DDS's shared memory. Under
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (as tests and benchmarks run) rmw_fastrtps
gives every participant shared memory + UDP whatever a Fast DDS XML profile says
(``rmw_fastrtps_shared_cpp`` ``create_participant``): a process with a UDP-only default
profile still had its ``dds.shm`` receive thread and received over shared memory. So a
process cannot be kept off ``/dev/shm`` there; see the README (Faults, stale shared
memory) for cleaning up after killed processes.
"""

from __future__ import annotations

import os
import tempfile

__all__ = ["LOOP_HEARTBEAT_MS", "REPLAY_HEARTBEAT_MS", "SLOW_ACKNACK_PROFILE",
           "heartbeat_environment", "heartbeat_profile", "slow_acknack_environment"]

# A writer frees the samples a reliable reader has acknowledged only when the reader's
# ACKNACK answers the writer's heartbeat (every 3 s by default), all at once and under the
# writer's lock: with 10 000-deep histories such a release stalls publishing for milliseconds
# (a replay's p99 lateness, a real-time tick). A short heartbeat keeps the batches small. Each
# heartbeat also wakes every reader, so the loop's real-time writers use the longest period
# that keeps the gain, and in lock-step extra heartbeats cost more than they save: only
# real-time nodes set one (nodes.base). Figures: docs/benchmarks.md and
# benchmarks/bench_bag.py.
LOOP_HEARTBEAT_MS = 50
REPLAY_HEARTBEAT_MS = 10


def heartbeat_profile(period_ms: int) -> str:
    """Fast DDS XML profile giving every writer of a process a heartbeat every ``period_ms``."""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="hysteresis_control_heartbeat_{period_ms}ms" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>{period_ms * 1_000_000}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""


def _profile_file(name: str, text: str) -> str:
    """Path of a Fast DDS XML profile in the temp directory, written if it differs from ``text``."""
    path = os.path.join(tempfile.gettempdir(), name)
    try:
        with open(path) as f:
            current = f.read()
    except FileNotFoundError:
        current = None
    if current != text:
        # Write-then-rename so a process starting concurrently never reads half a file.
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".xml")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return path


# A recorder's readers answer every heartbeat after heartbeatResponseDelay (5 ms by default),
# so a recorder of 10 topics beside the loop's writers sent about a thousand ACKNACKs a second.
# Waiting 50 ms answers several heartbeats with one, and a writer still frees its acknowledged
# samples in small batches.
SLOW_ACKNACK_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_reader profile_name="hysteresis_control_slow_acknack" is_default_profile="true">
    <times>
      <heartbeatResponseDelay><sec>0</sec><nanosec>50000000</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
"""


def _default_profile_environment(name: str, text: str) -> dict[str, str]:
    """``FASTRTPS_DEFAULT_PROFILES_FILE`` naming the profile ``text``, or nothing if the
    environment already names a profile file: the user's is kept."""
    if os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        return {}
    return {"FASTRTPS_DEFAULT_PROFILES_FILE": _profile_file(name, text)}


def heartbeat_environment(period_ms: int) -> dict[str, str]:
    """Environment variables that give a process's writers a heartbeat every ``period_ms``
    (:func:`heartbeat_profile`); set before ``rclpy.init()``."""
    return _default_profile_environment(f"hysteresis_control_fastdds_heartbeat_{period_ms}ms.xml",
                                        heartbeat_profile(period_ms))


def slow_acknack_environment() -> dict[str, str]:
    """Environment variables that make a process's readers answer heartbeats after 50 ms
    (:data:`SLOW_ACKNACK_PROFILE`), for the recorder; set before ``rclpy.init()``."""
    return _default_profile_environment("hysteresis_control_fastdds_slow_acknack.xml",
                                        SLOW_ACKNACK_PROFILE)
