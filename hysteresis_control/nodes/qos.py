"""QoS profiles of the loop topics, one per timing mode.

lock-step
    The plant advances only when u(k) has arrived, so a lost sample would stall
    the loop for good: RELIABLE. At most one sample per topic and step is in
    flight, so KEEP_LAST with a small depth never drops one; the depth of 10
    keeps a slow observer (bag recorder, RELIABLE) from losing samples while
    the loop races ahead.
real-time
    The plant holds the latest command, so an old sample is worth nothing and a
    retransmission would arrive after the next step anyway: BEST_EFFORT,
    KEEP_LAST 1.

Both are VOLATILE: a late joiner must not receive stale loop values. A
recorder that wants every sample subscribes RELIABLE (it matches both modes'
publishers only when they are RELIABLE, i.e. in lock-step; in real-time mode
it must subscribe BEST_EFFORT).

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

TimingMode = Literal["lockstep", "realtime"]

LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
REALTIME_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


def loop_qos(mode: TimingMode) -> QoSProfile:
    """QoS of every loop and diagnostic topic (``y``, ``v``, ``w``, ``u``, ...) in ``mode``.

    Parameters
    ----------
    mode
        ``"lockstep"`` or ``"realtime"``.

    Returns
    -------
    QoSProfile
        :data:`LOCKSTEP_QOS` or :data:`REALTIME_QOS`.
    """
    if mode == "lockstep":
        return LOCKSTEP_QOS
    if mode == "realtime":
        return REALTIME_QOS
    raise ValueError(f"mode={mode!r} is not one of ('lockstep', 'realtime')")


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
