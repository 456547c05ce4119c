"""rosbag2's ``metadata.yaml`` (version 9): the description every rosbag2 reader opens first.

rosbag2 writes the same mapping twice: as ``metadata.yaml`` under the key
``rosbag2_bagfile_information``, and bare in the MCAP file's ``rosbag2`` metadata record
(``serialized_metadata``), so a lone ``.mcap`` still describes its bag. QoS profiles are
a list of mappings in version 9 (a YAML string inside the channel metadata of the MCAP).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml
from rosbags.interfaces import Qos, QosTime

VERSION = 9


@dataclass(frozen=True)
class TopicCount:
    """One entry of ``topics_with_message_count``.

    Attributes
    ----------
    name, msgtype, type_hash : str
        Topic name, ROS type name and its RIHS01 hash.
    qos_profiles : list of dict
        Offered QoS profiles (:func:`qos_profile`).
    count : int
        Messages of the topic in the bag.
    """

    name: str
    msgtype: str
    type_hash: str
    qos_profiles: list[dict[str, Any]]
    count: int


def _time(value: QosTime) -> dict[str, int]:
    return {"sec": value.sec, "nsec": value.nsec}


def qos_profile(qos: Qos) -> dict[str, Any]:
    """A QoS profile as rosbag2 writes it (enum names in lower case, times as sec/nsec)."""
    return {
        "history": qos.history.name.lower(),
        "depth": qos.depth,
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "deadline": _time(qos.deadline),
        "lifespan": _time(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": _time(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": qos.avoid_ros_namespace_conventions,
    }


def qos_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` text of an MCAP channel's metadata."""
    return metadata_yaml([dict(profile) for profile in profiles]).strip()


def metadata_yaml(data: Any) -> str:
    """Block-style YAML, as rosbag2 and rosbags write their metadata."""
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=True)


def bag_metadata(file_name: str, topics: Sequence[TopicCount], first_ns: int, last_ns: int,
                 custom_data: Mapping[str, str]) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a one-file MCAP bag.

    Parameters
    ----------
    file_name : str
        The MCAP file, relative to the bag directory.
    topics : sequence of TopicCount
        Every topic with its message count.
    first_ns, last_ns : int
        Earliest and latest log time in the bag.
    custom_data : Mapping of str to str
        ``custom_data`` entries.

    Returns
    -------
    dict
        What goes under ``rosbag2_bagfile_information``.
    """
    count = sum(topic.count for topic in topics)
    start = {"nanoseconds_since_epoch": first_ns}
    duration = {"nanoseconds": max(0, last_ns - first_ns)}
    return {
        "version": VERSION,
        "storage_identifier": "mcap",
        "relative_file_paths": [file_name],
        "duration": duration,
        "starting_time": start,
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": topic.name, "type": topic.msgtype,
                                "serialization_format": "cdr",
                                "offered_qos_profiles": topic.qos_profiles,
                                "type_description_hash": topic.type_hash},
             "message_count": topic.count}
            for topic in topics],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": file_name, "starting_time": start, "duration": duration,
                   "message_count": count}],
        "custom_data": dict(custom_data) or None,
        "ros_distro": "jazzy",
    }
