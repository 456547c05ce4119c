"""Message types that appear in our bags: names, definitions, RIHS01 hashes, topic mapping.

Definitions and type hashes come from the rosbags Jazzy typestore; a test checks the
hashes against the ``.json`` type descriptions that the installed ROS packages ship.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from rosbags.typesys import Stores, get_typestore

FLOAT64 = "std_msgs/msg/Float64"
CLOCK = "rosgraph_msgs/msg/Clock"
STRING = "std_msgs/msg/String"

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
"""Relative names of the Float64 loop topics (the nodes' topic contract)."""
AFTER_THE_STEP = ("v", "compensation_error")
"""Loop topics whose sample k a lock-step run publishes only once u(k) has moved /clock to
k + 1 (the plant applies u(k) and then publishes v(k); the compensator's residual needs v(k)):
a recorded bag stamps them (k + 1)·ts (the run's last one, after which no clock comes, with the
last clock), the others k·ts, and ``simulate --bag`` does the same."""

CLOCK_TOPIC = "/clock"
APPLIED_TOPIC = "u_applied"
"""Float64 command the actuator applied at each real-time tick (absent in lock-step)."""
RUN_INFO_TOPIC = "/run_info"
LOOP_STATS_TOPIC = "loop_stats"
"""``std_msgs/msg/String`` JSON with the plant's timing figures (latched)."""

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
"""Typestore used to (de)serialize the few messages not decoded in bulk."""


@dataclass(frozen=True)
class MessageType:
    """What a rosbag2 connection needs to know about a message type.

    Attributes
    ----------
    name : str
        ROS type name, e.g. ``std_msgs/msg/Float64``.
    msgdef : str
        Concatenated ``ros2msg`` definition (stored as the MCAP schema).
    rihs01 : str
        ``RIHS01_…`` type description hash.
    """

    name: str
    msgdef: str
    rihs01: str


@cache
def message_type(name: str) -> MessageType:
    """Look up definition and hash of a ROS 2 Jazzy message type.

    Parameters
    ----------
    name : str
        ROS type name.

    Returns
    -------
    MessageType
        Definition and hash.
    """
    msgdef, _ = TYPESTORE.generate_msgdef(name, ros_version=2)
    return MessageType(name, msgdef, TYPESTORE.hash_rihs01(name))


def topic_type(topic: str) -> str:
    """Message type of one of our topics.

    Parameters
    ----------
    topic : str
        Topic name, relative or absolute.

    Returns
    -------
    str
        ``rosgraph_msgs/msg/Clock`` for ``/clock``, ``std_msgs/msg/String`` for
        ``/run_info`` and ``loop_stats``, else ``std_msgs/msg/Float64`` (every loop
        signal is a Float64).
    """
    if topic == CLOCK_TOPIC:
        return CLOCK
    if topic.rsplit("/", 1)[-1] in (RUN_INFO_TOPIC.lstrip("/"), LOOP_STATS_TOPIC):
        return STRING
    return FLOAT64
