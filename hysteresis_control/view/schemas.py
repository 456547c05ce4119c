"""What a Foxglove channel of one of our topics announces: its ROS 2 schema.

The loop's samples are forwarded as the CDR bytes DDS delivered, so a channel announces
the ``ros2msg`` definition of the topic's ROS type (type names:
:func:`hysteresis_control.topics.topic_type`; definitions: the ones our bags store, from
:mod:`hysteresis_control.bag.msgtypes`) and Foxglove decodes them as it decodes a bag.
"""

from __future__ import annotations

import foxglove

from hysteresis_control.bag.msgtypes import message_type

__all__ = ["MESSAGE_ENCODING", "channel_schema"]

MESSAGE_ENCODING = "cdr"
"""Encoding of a channel's messages: serialized ROS 2 messages, as DDS carries them."""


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
