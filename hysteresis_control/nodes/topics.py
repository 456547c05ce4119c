"""Topic names of the loop (the topic contract of DESIGN.md) and their wire format.

All loop topics are relative, so ``__ns:=`` and ``-r`` remaps move them; only
``/clock`` is absolute, as ROS sim time expects. The loop's edges carry
``std_msgs/msg/Float64``; the nodes exchange its serialized form directly (CDR: a
4-byte little-endian encapsulation header, then the double), which skips building a
message object per sample — the cheapest path through rclpy (measured in
``benchmarks/bench_transport.py``). Any ROS 2 tool sees ordinary Float64 messages.
"""

from __future__ import annotations

import struct

__all__ = ["LOOP_TOPICS", "DIAGNOSTIC_TOPICS", "encode", "decode"]

#: Edges of the loop (DESIGN.md topic contract).
LOOP_TOPICS = ("reference", "y", "w", "u", "v")
#: Diagnostics published once per step for analysis.
DIAGNOSTIC_TOPICS = ("tracking_error", "compensation_error", "sliding_surface", "modulation")

_CDR_LE = b"\x00\x01\x00\x00"
_DOUBLE = struct.Struct("<d")


def encode(x: float) -> bytes:
    """Serialized std_msgs/msg/Float64 holding ``x``."""
    return _CDR_LE + _DOUBLE.pack(x)


def decode(data: bytes) -> float:
    """The double of a serialized std_msgs/msg/Float64 (little- or big-endian CDR)."""
    if data[1] == 1:
        return _DOUBLE.unpack_from(data, 4)[0]
    return struct.unpack_from(">d", data, 4)[0]
