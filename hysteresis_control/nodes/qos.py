"""QoS of the loop topics, and the DDS transport of a node's process.

Loop edges and per-step diagnostics (``LOOP_QOS``): RELIABLE, VOLATILE, KEEP_LAST 10000.
In lock-step a lost sample would stall the loop for good, so RELIABLE; only one sample
per edge and step is in flight, but a recorder or viewer on the same topics must not
lose samples while it falls behind: a reliable keep-last writer drops what it holds beyond
its depth. At 1000 a recorder sharing two cores with a lock-step loop lost ~0.4 % of a
20 s run; 10 s of samples absorb that backlog (a recorder persistently slower than the
loop still loses data after 10 s of lag). Real time uses
the same profile: a BEST_EFFORT writer does not match a RELIABLE reader, so a
best-effort loop could not be recorded completely; on loopback nothing is lost, so
reliability costs no retransmissions (measured with ``hysteresis-control bench``).
VOLATILE: a late joiner must not act on stale loop values (a restarted peer is re-sent
the pending sample explicitly, see ``LoopNode.on_peer_return``).

``LATCHED_QOS`` (run summaries) keeps the last sample for late subscribers;
``CLOCK_QOS`` is /clock as rosbag2 and sim-time clients expect it.

Transport: Fast DDS's built-in transports put local traffic on shared memory;
:func:`transport_environment` can switch a process to UDP over loopback only.
Measured on the 2-core machine (``benchmarks/bench_transport.py``, medians of 3)
the two are equally fast for these 12-byte samples (lock-step round trip
p50 ~325-355 µs either way with LeanExecutor + SCHED_FIFO); UDP's advantage is
operational: a killed process leaves no ``/dev/shm`` lock files that make later
runs fall back to UDP anyway. Set it before ``rclpy.init()``, i.e. in the
environment of a node's process.
"""

from __future__ import annotations

import os
import tempfile
from typing import Literal

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

LOOP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
CLOCK_QOS = LOOP_QOS

TransportKind = Literal["builtin", "udp"]
TRANSPORT_KINDS: tuple[TransportKind, ...] = ("builtin", "udp")

# UDPv4 bound to loopback only: nothing leaves the machine even if the
# discovery range were widened.
UDP_LOOPBACK_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="hysteresis_control_udp_loopback" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>udp_loopback</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""


# A writer learns what a reliable reader holds from the reader's ACKNACK, which answers the
# writer's heartbeat (every 3 s by default). Until then every sample sent stays in the
# writer's history, and an ACKNACK releases them in one batch, under the writer's lock:
# with a 10 000-deep history a replay's publishes stalled for milliseconds (p99 lateness
# 7.5-20 ms at ×1 with a recorder subscribed); a 10 ms heartbeat keeps that batch small
# (p99 0.43-0.83 ms, every sample delivered; benchmarks/bench_bag.py). The loop's writers
# do the same in real time: with ~10 writers the releases stalled a tick every few hundred
# ms; with the 10 ms heartbeat, stale ticks fell from a median 0.84 % to 0.36 % and jitter
# p99 from 158 to 113 µs in 6 interleaved 10-s pairs (better in 5), while lock-step ran a
# median 2.17× against 2.44× real time, so only real-time nodes use it (nodes.base).
FAST_HEARTBEAT_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="hysteresis_control_fast_heartbeat" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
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
    environment already names a profile file: the user's (or the UDP transport's) is kept."""
    if os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        return {}
    return {"FASTRTPS_DEFAULT_PROFILES_FILE": _profile_file(name, text)}


def fast_heartbeat_environment() -> dict[str, str]:
    """Environment variables that give a process's writers a 10 ms heartbeat
    (:data:`FAST_HEARTBEAT_PROFILE`); set before ``rclpy.init()``."""
    return _default_profile_environment("hysteresis_control_fastdds_fast_heartbeat.xml",
                                        FAST_HEARTBEAT_PROFILE)


def slow_acknack_environment() -> dict[str, str]:
    """Environment variables that make a process's readers answer heartbeats after 50 ms
    (:data:`SLOW_ACKNACK_PROFILE`), for the recorder; set before ``rclpy.init()``."""
    return _default_profile_environment("hysteresis_control_fastdds_slow_acknack.xml",
                                        SLOW_ACKNACK_PROFILE)


def transport_environment(kind: TransportKind = "udp") -> dict[str, str]:
    """Environment variables that select the DDS transport of a node's process.

    Parameters
    ----------
    kind
        ``"udp"``: UDP over loopback only (:data:`UDP_LOOPBACK_PROFILE`, written
        once to the temp directory); ``"builtin"``: Fast DDS's defaults
        (shared memory + UDP), i.e. no variable.

    Returns
    -------
    dict of str to str
        Variables to merge into the environment before ``rclpy.init()``;
        ``FASTRTPS_DEFAULT_PROFILES_FILE`` for ``"udp"``. Profiles do not
        need to match across processes: a UDP-only participant and a
        built-in one talk over UDP.
    """
    if kind == "builtin":
        return {}
    if kind != "udp":
        raise ValueError(f"kind={kind!r} is not one of {TRANSPORT_KINDS}")
    return {"FASTRTPS_DEFAULT_PROFILES_FILE":
            _profile_file("hysteresis_control_fastdds_udp_loopback.xml", UDP_LOOPBACK_PROFILE)}
