"""``read_bag`` against independent readers, on intact, truncated and non-bag paths."""

import shutil
from io import BytesIO

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader

from hysteresis_control.bag import reader
from hysteresis_control.bag.cdr import encode_float64
from hysteresis_control.bag.errors import BagError
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.writer import BagWriter, write_trajectory
from hysteresis_control.topics import FLOAT64, LOOP_QOS, LOOP_TOPICS
from lockstep_stamps import expected_stamps


def test_values_times_and_run_info(written_bag, trajectory, run_metadata):
    bag = read_bag(written_bag)
    assert bag.damage is None
    steps = len(trajectory["t"])
    for name in LOOP_TOPICS:
        topic = bag.topics["/" + name]
        assert topic.values.view(np.uint64).tolist() == trajectory[name].view(np.uint64).tolist()
        assert topic.log_time_ns.tolist() == expected_stamps(name, steps)
    assert bag.topics["/clock"].values.tolist() == bag.topics["/clock"].log_time_ns.tolist()
    assert bag.run_info["parameters"] == run_metadata["parameters"]
    assert bag.message_count == steps * (len(LOOP_TOPICS) + 1) + 1


def test_keep_raw_returns_the_file_bytes_of_each_topic(written_bag):
    bag = read_bag(written_bag, keep_raw=True)
    expected: dict[str, list[bytes]] = {}
    with open(next(written_bag.glob("*.mcap")), "rb") as f:
        channels = {}
        for record in StreamReader(f).records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                expected.setdefault(channels[record.channel_id], []).append(record.data)
    assert {name: topic.raw for name, topic in bag.topics.items()} == expected
    order = np.concatenate([t.sequence for t in bag.topics.values()])
    assert sorted(order.tolist()) == list(range(bag.message_count))


def test_complete_bag_reads_as_its_mcap_file_does_through_the_stream_reader(written_bag):
    """The bag directory goes through rosbags' AnyReader, its lone .mcap file through mcap's
    stream reader: two readers, one result."""
    indexed = read_bag(written_bag, keep_raw=True)
    streamed = read_bag(next(written_bag.glob("*.mcap")), keep_raw=True)
    assert indexed.damage is None and streamed.damage is None
    assert list(indexed.topics) == list(streamed.topics)
    for name, topic in indexed.topics.items():
        other = streamed.topics[name]
        assert (topic.msgtype, topic.offered_qos) == (other.msgtype, other.offered_qos)
        assert topic.log_time_ns.tolist() == other.log_time_ns.tolist()
        assert topic.sequence.tolist() == other.sequence.tolist()
        assert topic.raw == other.raw
    assert indexed.run_info == streamed.run_info


@pytest.mark.parametrize(("processes", "span_ns"), [(2, None), (3, None), (3, 1)])
def test_a_bag_read_by_several_processes_reads_as_by_one(tmp_path, monkeypatch, written_bag,
                                                         processes, span_ns):
    """Windows of the time span read side by side give what one reader gives, message for
    message and in the same order, also when metadata.yaml's span is wrong (1 ns: all but
    the last window empty)."""
    bag = tmp_path / "bag"
    shutil.copytree(written_bag, bag)
    if span_ns is not None:
        meta = bag / "metadata.yaml"
        info = yaml.safe_load(meta.read_text())
        info["rosbag2_bagfile_information"]["duration"] = {"nanoseconds": span_ns}
        meta.write_text(yaml.safe_dump(info))
    monkeypatch.setattr(reader, "SPLIT_MESSAGES", 1000)   # the test bag has ~32 000
    monkeypatch.setattr(reader.os, "sched_getaffinity", lambda pid: set(range(processes)))
    one = read_bag(bag, keep_raw=True)
    several = read_bag(bag, keep_raw=True, processes=processes)
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(reader._windows(info, processes)) == processes
    assert several.damage is None and list(several.topics) == list(one.topics)
    for name, topic in one.topics.items():
        other = several.topics[name]
        assert (topic.msgtype, topic.offered_qos) == (other.msgtype, other.offered_qos)
        assert other.log_time_ns.dtype == other.sequence.dtype == np.int64
        assert topic.log_time_ns.tolist() == other.log_time_ns.tolist()
        assert topic.sequence.tolist() == other.sequence.tolist()
        assert topic.raw == other.raw
        assert (topic.values is None and other.values is None
                or topic.values.tobytes() == other.values.tobytes())
    assert several.run_info == one.run_info


def test_stamps_that_go_back_in_the_file_read_in_log_time_order_through_both_readers(tmp_path):
    """Messages written out of stamp order come back sorted by stamp, the file's order among
    equal stamps, whether rosbags (the directory) or mcap's stream reader (the lone .mcap,
    which must reorder them itself) reads the bag."""
    stamps = [3, 1, 2, 2, 5, 4]
    with BagWriter(tmp_path / "bag", {}) as writer:
        y, u = writer.add_topic("/y", FLOAT64, LOOP_QOS), writer.add_topic("/u", FLOAT64, LOOP_QOS)
        writer.write_many((stamp * 1_000_000, topic, data)
                          for stamp, topic, data in zip(stamps * 2, [y] * 6 + [u] * 6,
                                                        encode_float64(np.arange(12.0))))
    for path in (tmp_path / "bag", next((tmp_path / "bag").glob("*.mcap"))):
        bag = read_bag(path)
        assert bag.topics["/y"].log_time_ns.tolist() == [s * 1_000_000 for s in sorted(stamps)]
        assert bag.topics["/y"].values.tolist() == [1, 2, 3, 0, 5, 4]   # 2 and 3 keep file order
        assert bag.topics["/u"].values.tolist() == [7, 8, 9, 6, 11, 10]
        # Across topics too: by stamp, and within a stamp /y's before /u's, as in the file.
        in_order = sorted((position, name, value) for name in ("/y", "/u")
                          for position, value in zip(bag.topics[name].sequence.tolist(),
                                                     bag.topics[name].values.tolist()))
        assert [value for _, _, value in in_order] == [1, 7, 2, 3, 8, 9, 0, 6, 5, 11, 4, 10]


def _messages_before_damage(data: bytes) -> dict[str, int]:
    """What the plain mcap stream reader yields from a truncated file before it fails."""
    channels, counts = {}, {}
    try:
        for record in StreamReader(BytesIO(data)).records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                counts[channels[record.channel_id]] = counts.get(channels[record.channel_id], 0) + 1
    except Exception:  # noqa: BLE001 - any failure marks the end of the readable part
        pass
    return counts


@pytest.fixture(scope="module")
def killed_bag(tmp_path_factory, trajectory):
    """A 3-chunk bag as a SIGKILLed recorder leaves it: no metadata.yaml, file cut short."""
    long = {name: np.tile(values, 3) for name, values in trajectory.items() if name != "t"}
    bag = write_trajectory(tmp_path_factory.mktemp("killed") / "run", long, 1e-3,
                           {"mode": "real-time"})
    (bag / "metadata.yaml").unlink()
    mcap = next(bag.glob("*.mcap"))
    data = mcap.read_bytes()
    cut = int(len(data) * 0.6)
    mcap.write_bytes(data[:cut])
    return bag, data[:cut], len(data) - cut


def test_truncated_bag_recovers_every_complete_chunk(killed_bag):
    path, data, _ = killed_bag
    expected = _messages_before_damage(data)
    bag = read_bag(path)
    assert {name: t.count for name, t in bag.topics.items()} == expected
    assert 0 < bag.topics["/y"].count < 7500
    assert bag.run_info["mode"] == "real-time"  # from /run_info, metadata.yaml is gone
    problems = " ".join(bag.damage.problems)
    assert "metadata.yaml missing" in problems and "without MCAP summary/footer" in problems
    assert 0 < bag.damage.lost_bytes < len(data)
    assert bag.damage.readable_until_ns == max(t.log_time_ns.max() for t in bag.topics.values())


def test_a_chunk_rosbags_cannot_decompress_is_reported_as_damage(tmp_path, trajectory):
    """rosbags raises its own zstd module's error on a broken chunk: the bag is read as
    damaged, up to that chunk, instead of failing with the error."""
    long = {name: np.tile(values, 3) for name, values in trajectory.items() if name != "t"}
    bag = write_trajectory(tmp_path / "run", long, 1e-3, {"mode": "lock-step"})
    mcap = next(bag.glob("*.mcap"))
    with mcap.open("rb") as file:
        chunks = sorted(make_reader(file).get_summary().chunk_indexes,
                        key=lambda chunk: chunk.chunk_start_offset)
    assert len(chunks) > 1
    last = chunks[-1]
    frame = last.chunk_start_offset + 1 + 8 + 8 + 8 + 8 + 4 + 4 + len(last.compression) + 8
    data = bytearray(mcap.read_bytes())
    data[frame : frame + 8] = b"\xff" * 8   # the zstd frame's magic number and header
    mcap.write_bytes(bytes(data))
    result = read_bag(bag)
    assert 0 < result.topics["/y"].count < 7500
    assert "ZstdError" in " ".join(result.damage.problems)


def test_lost_footer_and_wrong_counts_are_reported(tmp_path, written_bag):
    bag = tmp_path / "bag"
    shutil.copytree(written_bag, bag)
    mcap = next(bag.glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[:-200])  # lose the footer only: every chunk is intact
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("message_count: 1\n", "message_count: 2\n", 1))
    result = read_bag(bag)
    assert result.topics["/y"].count == len(read_bag(written_bag).topics["/y"].values)
    problems = " ".join(result.damage.problems)
    assert "without MCAP summary/footer" in problems
    assert "lists 2 messages on /run_info, the file holds 1" in problems


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p / "nothing", "no such file"),
        (lambda p: (p / "empty").mkdir() or p / "empty", "not a bag"),
        (lambda p: (p / "x.mcap").write_text("hello") and p / "x.mcap", "not an MCAP file"),
        (lambda p: (p / "metadata.yaml").write_text("- [") and p, "not a rosbag2 metadata"),
        (lambda p: (p / "b.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(5)) and p / "b.mcap",
         "nothing could be"),
    ],
)
def test_unusable_paths_raise_bag_error_naming_the_file(tmp_path, make, message):
    path = make(tmp_path)
    with pytest.raises(BagError, match=message) as info:
        read_bag(path)
    assert str(path.name) in str(info.value)


def test_sqlite_bags_are_refused_clearly(tmp_path):
    (tmp_path / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n"
        "  relative_file_paths: [a.db3]\n"
    )
    with pytest.raises(BagError, match="sqlite3"):
        read_bag(tmp_path)
