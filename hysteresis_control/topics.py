"""The loop's topic contract: topic names, message types, QoS, and the Float64 wire format.

The nodes, the bag tools and the benchmarks all take these from here. Nothing here imports
rclpy or rosbags at import time: :meth:`TopicQos.to_rclpy` and :meth:`TopicQos.to_rosbags`
import their library when called.

Names are relative, so ``__ns:=`` and ``-r`` remaps move them; only ``/clock`` and
``/run_info`` are absolute (ROS sim time expects ``/clock``). Every loop signal is a
``std_msgs/msg/Float64``; the nodes exchange its serialized form directly (CDR: a 4-byte
little-endian encapsulation header, then the double), which skips building a message object
per sample. Any ROS 2 tool sees ordinary Float64 messages.

QoS of the loop topics (:data:`LOOP_QOS`): reliable, volatile, keep-last 10 000. In lock-step
a lost sample would stall the loop for good, so reliable; only one sample per edge and step is
in flight, but a recorder or viewer on the same topics must not lose samples while it falls
behind: a reliable keep-last writer drops what it holds beyond its depth, and 10 s of samples
absorb a recorder's backlog on a loaded machine. Real time uses the same profile: a
best-effort writer does not match a reliable reader, so a best-effort loop could not be
recorded completely. Volatile: a late joiner must not act on stale loop values (a restarted
peer is re-sent the pending sample explicitly, see ``LoopNode.on_peer_return``).
:data:`LATCHED_QOS` (run descriptions and summaries) keeps the last sample for late
subscribers, like ``/robot_description``.
"""

from __future__ import annotations

import importlib
import struct
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.qos import QoSProfile
    from rosbags.interfaces import Qos

__all__ = ["AFTER_THE_STEP", "APPLIED_TOPIC", "CDR_LE_HEADER", "CLOCK", "CLOCK_QOS",
           "CLOCK_TOPIC", "DIAGNOSTICS", "DIAGNOSTICS_TOPIC", "FLOAT64", "LATCHED_QOS", "LOOP_QOS",
           "LOOP_STATS_TOPIC", "LOOP_TOPICS", "RUN_INFO_TOPIC", "SAFE_STATE_TOPIC",
           "SATURATION_TOPIC", "STRING", "VIEW_FEED_QOS", "TopicQos", "decode", "encode",
           "message_class", "qos_of", "topic_type", "view_feed_topic"]

FLOAT64 = "std_msgs/msg/Float64"
CLOCK = "rosgraph_msgs/msg/Clock"
STRING = "std_msgs/msg/String"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"

LOOP_TOPICS = (
    "reference",
    "y",
    "w",
    "u",
    "v",
    "tracking_error",
    "compensation_error",
    "sliding_surface",
    "modulation",
)
"""Relative names of the Float64 topics every step publishes: the loop's edges, then its
diagnostics."""
AFTER_THE_STEP = ("v", "compensation_error")
"""Loop topics whose sample k a lock-step run publishes only once u(k) has moved /clock to
k + 1 (the plant applies u(k) and then publishes v(k); the compensator's residual needs v(k)):
a recorded bag stamps them (k + 1)·ts (the run's last one too, though no clock comes after it),
the others k·ts, and ``simulate --bag`` does the same."""
APPLIED_TOPIC = "u_applied"
"""Float64 command the actuator applied at each real-time tick (absent in lock-step)."""
CLOCK_TOPIC = "/clock"
RUN_INFO_TOPIC = "/run_info"
"""``std_msgs/msg/String`` JSON describing the run (latched)."""
LOOP_STATS_TOPIC = "loop_stats"
"""``std_msgs/msg/String`` JSON with the plant's timing figures (latched)."""
SATURATION_TOPIC = "saturation"
"""Float64 the plant publishes, before y(k+1), on each step k at which a limit of the actuator's
guard acted: 0 never, else ± the sum of the flags 1 command, 2 slew, 4 output, + for the upper
limit (:attr:`~hysteresis_control.core.hysteresis.HystereticActuator.saturation`)."""
SAFE_STATE_TOPIC = "safe_state"
"""Float64 1.0 the controller publishes (latched) when the loop enters its safe state
(:mod:`hysteresis_control.core.safety`); the compensator goes to pass-through on it."""
DIAGNOSTICS_TOPIC = "/diagnostics"
""":data:`DIAGNOSTICS` where every loop node reports its counters and state once a second
(``nodes.health``), as ROS 2 tools expect it."""


def topic_type(topic: str) -> str:
    """Message type of one of our topics.

    Parameters
    ----------
    topic : str
        Topic name, relative or absolute.

    Returns
    -------
    str
        :data:`CLOCK` for ``/clock``, :data:`DIAGNOSTICS` for ``/diagnostics``, :data:`STRING`
        for ``/run_info`` and ``loop_stats``, else :data:`FLOAT64` (every loop signal is a
        Float64).
    """
    if topic == CLOCK_TOPIC:
        return CLOCK
    if topic == DIAGNOSTICS_TOPIC:
        return DIAGNOSTICS
    if topic.rsplit("/", 1)[-1] in (RUN_INFO_TOPIC.lstrip("/"), LOOP_STATS_TOPIC):
        return STRING
    return FLOAT64


def message_class(msgtype: str) -> type:
    """Python class of a ROS message type name such as ``std_msgs/msg/Float64`` (imports its
    package, which a ROS installation provides)."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


@dataclass(frozen=True)
class TopicQos:
    """A reliable keep-last QoS profile, in no library's type.

    Attributes
    ----------
    depth : int
        Keep-last history depth.
    latched : bool
        Transient-local durability (late subscribers get the last ``depth`` samples)
        instead of volatile.
    """

    depth: int
    latched: bool = False

    def to_rclpy(self) -> QoSProfile:
        """The profile as rclpy's :class:`~rclpy.qos.QoSProfile` (imports rclpy)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        durability = DurabilityPolicy.TRANSIENT_LOCAL if self.latched else DurabilityPolicy.VOLATILE
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                          reliability=ReliabilityPolicy.RELIABLE, durability=durability)

    def to_rosbags(self) -> Qos:
        """The profile as rosbags' :class:`~rosbags.interfaces.Qos`, as rosbag2 (Jazzy) writes an
        offered profile into bag metadata: infinite deadline, lifespan and lease (imports
        rosbags)."""
        from rosbags.interfaces import (
            Qos,
            QosDurability,
            QosHistory,
            QosLiveliness,
            QosReliability,
            QosTime,
        )

        infinite = QosTime(sec=9223372036, nsec=854775807)   # RMW_DURATION_INFINITE
        durability = QosDurability.TRANSIENT_LOCAL if self.latched else QosDurability.VOLATILE
        return Qos(history=QosHistory.KEEP_LAST, depth=self.depth,
                   reliability=QosReliability.RELIABLE, durability=durability,
                   deadline=infinite, lifespan=infinite, liveliness=QosLiveliness.AUTOMATIC,
                   liveliness_lease_duration=infinite, avoid_ros_namespace_conventions=False)


LOOP_QOS = TopicQos(depth=10_000)
"""QoS of every Float64 loop topic: ten seconds at 1 kHz (see the module docstring)."""
CLOCK_QOS = LOOP_QOS
"""QoS of ``/clock`` in lock-step: one sample per step, as reliable as the loop edges."""
LATCHED_QOS = TopicQos(depth=1, latched=True)
"""QoS of ``/run_info`` and ``loop_stats``."""


def qos_of(msgtype: str) -> TopicQos:
    """QoS under which the bag tools record and replay a topic of this type: :data:`LATCHED_QOS`
    for the :data:`STRING` run descriptions and summaries, else :data:`LOOP_QOS`."""
    return LATCHED_QOS if msgtype == STRING else LOOP_QOS


VIEW_FEED_QOS = TopicQos(depth=100)
"""QoS of a loop topic's view feed (:func:`view_feed_topic`): keep-last, so a slow viewer never
holds its writer back; one second of a 100 Hz feed."""


def view_feed_topic(topic: str) -> str:
    """The view feed of a loop topic: ``view/<name>`` beside it (``u`` → ``view/u``, ``/ns/u`` →
    ``/ns/view/u``), where the node publishing the topic also publishes its samples decimated
    to ``view_rate`` (:mod:`hysteresis_control.nodes.view_feed`)."""
    namespace, slash, name = topic.rpartition("/")
    return f"{namespace}{slash}view/{name}"


CDR_LE_HEADER = b"\x00\x01\x00\x00"
"""Encapsulation header of a little-endian CDR message."""
_DOUBLE = struct.Struct("<d")
_DOUBLE_BE = struct.Struct(">d")


def encode(x: float) -> bytes:
    """Serialized ``std_msgs/msg/Float64`` holding ``x``."""
    return CDR_LE_HEADER + _DOUBLE.pack(x)


def decode(data: bytes) -> float:
    """The double of a serialized ``std_msgs/msg/Float64`` (little- or big-endian CDR)."""
    if data[1] == 1:
        return _DOUBLE.unpack_from(data, 4)[0]
    return _DOUBLE_BE.unpack_from(data, 4)[0]
