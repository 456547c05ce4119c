"""Bags from ``write_trajectory`` read back with rosbags and with the plain mcap reader."""

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String

from hysteresis_control import __version__
from hysteresis_control.bag.errors import BagError
from hysteresis_control.bag.writer import BagWriter, default_bag_path, write_trajectory
from hysteresis_control.topics import LOOP_TOPICS
from lockstep_stamps import expected_stamps

TS = 1e-3

ROS_TYPES = {"std_msgs/msg/Float64": Float64, "rosgraph_msgs/msg/Clock": Clock,
             "std_msgs/msg/String": String}


def shipped_type_hash(msgtype):
    """RIHS01 from the type description JSON that the installed ROS package ships."""
    package, _, name = msgtype.split("/")
    prefixes = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) + [sys.prefix]
    for prefix in filter(None, prefixes):
        path = Path(prefix, "share", package, "msg", f"{name}.json")
        if path.exists():
            return json.loads(path.read_text())["type_hashes"][0]["hash_string"]
    raise FileNotFoundError(msgtype)


def bits(values):
    return np.asarray(values, dtype=np.float64).view(np.uint64).tolist()


def _metadata(bag):
    """``rosbag2_bagfile_information`` of a bag's metadata.yaml."""
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_rosbags_reads_every_value_bit_exact(written_bag, trajectory):
    steps = len(trajectory["t"])
    store = get_typestore(Stores.ROS2_JAZZY)
    seen: dict[str, list] = {}
    stamps: dict[str, list] = {}
    with Reader(written_bag) as reader:
        for conn, stamp, data in reader.messages():
            msg = store.deserialize_cdr(data, conn.msgtype)
            seen.setdefault(conn.topic, []).append(msg)
            stamps.setdefault(conn.topic, []).append(stamp)
    for name in LOOP_TOPICS:
        assert bits([m.data for m in seen["/" + name]]) == bits(trajectory[name])
        assert stamps["/" + name] == expected_stamps(name, steps)
    assert [m.clock.sec * 10**9 + m.clock.nanosec for m in seen["/clock"]] == stamps["/clock"]


def test_plain_mcap_reader_and_rclpy_decode_agree(written_bag, trajectory):
    values: dict[str, list] = {}
    with open(next(written_bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            msg = deserialize_message(message.data, ROS_TYPES[schema.name])
            values.setdefault(channel.topic, []).append(msg)
        summary = reader.get_summary()
    for name in LOOP_TOPICS:
        assert bits([m.data for m in values["/" + name]]) == bits(trajectory[name])
    steps = len(trajectory["t"])
    assert len(values["/clock"]) == steps
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert summary.statistics.message_count == steps * (len(LOOP_TOPICS) + 1) + 1


def test_bag_describes_its_run_everywhere(written_bag, run_metadata):
    expected = dict(run_metadata, ts=TS, package_version=__version__)
    meta = _metadata(written_bag)
    custom = {k.split(".", 1)[1]: json.loads(v) for k, v in meta["custom_data"].items()}
    assert custom == expected
    with open(next(written_bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f)
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        run_info = [deserialize_message(m.data, String)
                    for _, _, m in reader.iter_messages(topics=["/run_info"])]
    in_file = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
    assert in_file["custom_data"] == meta["custom_data"]
    assert [json.loads(m.data) for m in run_info] == [expected]


def test_topic_metadata_follows_rosbag2_conventions(written_bag, trajectory):
    meta = _metadata(written_bag)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    for entry in meta["topics_with_message_count"]:
        topic = entry["topic_metadata"]
        assert topic["type_description_hash"] == shipped_type_hash(topic["type"])
        (qos,) = topic["offered_qos_profiles"]
        assert qos["reliability"] == "reliable" and qos["history"] == "keep_last"
        expected = 1 if topic["name"] == "/run_info" else len(trajectory["t"])
        assert entry["message_count"] == expected


def test_existing_bag_is_never_overwritten(written_bag, trajectory):
    before = (written_bag / "metadata.yaml").read_bytes()
    with pytest.raises(BagError, match="exists already") as info:
        write_trajectory(written_bag, trajectory, TS, {})
    assert info.value.path == written_bag
    assert (written_bag / "metadata.yaml").read_bytes() == before


def test_unequal_lengths_are_refused(tmp_path):
    with pytest.raises(ValueError, match="differ in length"):
        write_trajectory(tmp_path / "bag", {"y": np.zeros(3), "u": np.zeros(4)}, TS, {})


def test_metadata_must_be_json(tmp_path):
    with pytest.raises(TypeError):
        BagWriter(tmp_path / "bag", {"bad": object()})


def test_default_bag_path():
    assert str(default_bag_path("exp_1")) == "bags/exp_1"
    assert default_bag_path().parent.name == "bags"
    with pytest.raises(ValueError):
        default_bag_path("../escape")
