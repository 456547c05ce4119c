"""Topic names and QoS of the loop (the topic contract of DESIGN.md).

All loop topics are relative, so ``__ns:=`` and ``-r`` remaps move them; only
``/clock`` is absolute, as ROS sim time expects.

QoS: every loop edge is reliable, volatile, keep-last with a deep queue — in lock-step
only one sample per edge is ever in flight, but a recorder or viewer subscribed to the
same topics must not lose samples when it falls behind for a moment. ``loop_stats`` is
transient-local (latched) so a late tool still sees the final figures.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["LOOP_TOPICS", "DIAGNOSTIC_TOPICS", "loop", "latched", "clock"]

#: Edges of the loop (DESIGN.md topic contract).
LOOP_TOPICS = ("reference", "y", "w", "u", "v")
#: Diagnostics published once per step for analysis.
DIAGNOSTIC_TOPICS = ("tracking_error", "compensation_error", "sliding_surface", "modulation")

_DEPTH = 1000  # one second of samples at 1 kHz


def loop() -> QoSProfile:
    """Loop edges and per-step diagnostics."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def latched() -> QoSProfile:
    """Run summaries: the last sample is kept for late subscribers."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def clock() -> QoSProfile:
    """/clock as rosbag2 and the sim-time clients expect it."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
