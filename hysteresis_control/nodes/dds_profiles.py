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

# A writer learns what a reliable reader holds from the reader's ACKNACK, which answers the
# writer's heartbeat (every 3 s by default). Until then every sample sent stays in the
# writer's history, and an ACKNACK releases them in one batch, under the writer's lock:
# with a 10 000-deep history a replay's publishes stalled for milliseconds (p99 lateness
# 7.5-20 ms at ×1 with a recorder subscribed); a 10 ms heartbeat keeps that batch small
# (p99 0.43-0.83 ms, every sample delivered; benchmarks/bench_bag.py), and the player keeps
# it (REPLAY_HEARTBEAT_MS): at 50 ms it replayed as fast as possible at 74 700 messages/s
# against 97 800. The loop's writers do the same in real time: with ~10 writers the releases
# stalled a tick every few hundred ms; with a 10 ms heartbeat, stale ticks fell from a
# median 0.84 % to 0.36 % and jitter p99 from 158 to 113 µs in 6 interleaved 10-s pairs.
# 50 ms (LOOP_HEARTBEAT_MS) keeps that: in 3 interleaved 20-s pairs stale 0.26/0.64/0.31 %
# against 0.32/0.36/0.41 %, jitter p99 84/179/100 against 109/102/110 µs, CPU 65-74 %
# against 72-78 %; every heartbeat is a message that wakes each reader, so a recorder beside
# the loop woke ~550 times a second less (11.6-13.3 % of a core against 13.1-13.4 %). In
# lock-step extra heartbeats cost more than they save (median 2.17× against 2.44× real
# time at 10 ms), so only real-time nodes set one (nodes.base).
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
# so at the loop writers' 10 ms heartbeat a recorder of 10 topics sent ~1000 ACKNACKs a second:
# its Fast DDS event thread took 2.4-2.7 % of a core beside a real-time loop. Waiting 50 ms
# answers ~5 heartbeats with one (0.75-0.83 %), and a writer still frees its acknowledged
# samples in batches of ~50 rather than thousands.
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
