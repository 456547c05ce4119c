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
"""

from __future__ import annotations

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
