"""QoS the recorder asks for and the player offers, and how both appear in bag metadata.

The loop topics are reliable, volatile, keep-last. ``LOOP_QOS_DEPTH`` is 10000 samples,
ten seconds of a 1 kHz topic, as the nodes offer it (see ``hysteresis_control.nodes.qos``):
the recorder shares two cores with the loop and may fall behind for seconds, and reliable
delivery then keeps the samples queued instead of dropping them. ``/run_info`` is transient-local with depth 1 so
a late-joining viewer still gets the run's description, like ``/robot_description``.
"""

from __future__ import annotations

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

LOOP_QOS_DEPTH = 10000
"""Keep-last depth of every loop topic (ten seconds at 1 kHz)."""

# rosbag2 (Jazzy) writes RMW_DURATION_INFINITE as this sec/nsec pair in metadata.yaml.
_INFINITE = QosTime(sec=9223372036, nsec=854775807)


def _profile(depth: int, durability: QosDurability) -> Qos:
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=QosReliability.RELIABLE,
        durability=durability,
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )


LOOP_QOS = _profile(LOOP_QOS_DEPTH, QosDurability.VOLATILE)
"""Offered profile of the Float64 loop topics and ``/clock``."""

LATCHED_QOS = _profile(1, QosDurability.TRANSIENT_LOCAL)
"""Offered profile of ``/run_info``."""
