"""Definitions and RIHS01 hashes of the message types in our bags (their names and topics:
:mod:`hysteresis_control.topics`).

Definitions and type hashes come from the rosbags Jazzy typestore; a test checks the
hashes against the ``.json`` type descriptions that the installed ROS packages ship.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

from rosbags.typesys import Stores, get_typestore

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
