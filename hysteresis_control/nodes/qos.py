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
    path = os.path.join(tempfile.gettempdir(), "hysteresis_control_fastdds_udp_loopback.xml")
    try:
        with open(path) as f:
            current = f.read()
    except FileNotFoundError:
        current = None
    if current != UDP_LOOPBACK_PROFILE:
        # Write-then-rename so a process starting concurrently never reads half a file.
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".xml")
        with os.fdopen(fd, "w") as f:
            f.write(UDP_LOOPBACK_PROFILE)
        os.replace(tmp, path)
    return {"FASTRTPS_DEFAULT_PROFILES_FILE": path}
