"""What a Foxglove channel of a loop topic carries: the topic's ROS 2 type and its schema.

The loop's samples are forwarded as the CDR bytes DDS delivered, so a channel announces
the ``ros2msg`` definition of the ROS type (the one our bags store, from
:mod:`hysteresis_control.bag.msgtypes`) and Foxglove decodes them as it decodes a bag.
"""

from __future__ import annotations

import foxglove

from hysteresis_control.bag.msgtypes import message_type
from hysteresis_control.topics import topic_type

__all__ = ["DIAGNOSTICS_TOPIC", "DIAGNOSTICS", "MESSAGE_ENCODING", "channel_schema", "viewer_type"]

DIAGNOSTICS_TOPIC = "/diagnostics"
"""Where every loop node reports its counters and state once a second (``nodes.health``)."""
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
MESSAGE_ENCODING = "cdr"


def viewer_type(topic: str) -> str:
    """ROS type name of a topic the viewer serves.

    Parameters
    ----------
    topic : str
        Topic name, relative or absolute.

    Returns
    -------
    str
        ``diagnostic_msgs/msg/DiagnosticArray`` for ``/diagnostics``, else the type our
        bags give the topic (:func:`~hysteresis_control.topics.topic_type`).
    """
    return DIAGNOSTICS if topic == DIAGNOSTICS_TOPIC else topic_type(topic)


def channel_schema(msgtype: str) -> foxglove.Schema:
    """Foxglove schema of a ROS 2 message type: its ``ros2msg`` definition.

    Parameters
    ----------
    msgtype : str
        ROS type name, e.g. ``std_msgs/msg/Float64``.

    Returns
    -------
    foxglove.Schema
        Named as the ROS type, encoding ``ros2msg``.
    """
    return foxglove.Schema(name=msgtype, encoding="ros2msg",
                           data=message_type(msgtype).msgdef.encode())
