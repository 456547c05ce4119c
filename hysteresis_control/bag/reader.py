"""Read a rosbag2 MCAP bag (intact or truncated) into per-topic numpy arrays.

One code path serves intact bags and bags of a killed recorder: the file is walked
record by record from the start with framing checks, records are parsed with the plain
``mcap`` library's record classes, and every chunk that is complete on disk is used. A
file that ends before its footer is reported as damaged, with what was lost, instead of
failing. Float64 and Clock payloads are decoded in bulk with numpy
(:mod:`~hysteresis_control.bag.cdr`); other types keep their CDR bytes.
"""

from __future__ import annotations

import json
import struct
from collections import defaultdict
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

import numpy as np
import yaml
import zstandard
from lz4.frame import decompress as lz4_decompress
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Metadata, Schema

from .cdr import decode_clock, decode_float64
from .errors import BagError
from .msgtypes import CLOCK, FLOAT64, RUN_INFO_TOPIC, STRING, TYPESTORE
from .runinfo import from_custom_data

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")
# Message record body: channel_id u16, sequence u32, log_time u64, publish_time u64, data.
_MESSAGE_DATA = 2 + 4 + 8 + 8
_LOG_TIME = _RECORD_HEAD.size + 2 + 4
_BULK = {FLOAT64: decode_float64, CLOCK: decode_clock}
_DECOMPRESS = {
    "": lambda data, size: data,
    "zstd": lambda data, size: zstandard.ZstdDecompressor().decompress(data, max_output_size=size),
    "lz4": lambda data, size: lz4_decompress(data),
}


@dataclass(frozen=True)
class TopicData:
    """All messages of one topic, in file order.

    Attributes
    ----------
    name : str
        Topic name as recorded.
    msgtype : str
        ROS type name.
    offered_qos : str
        ``offered_qos_profiles`` YAML from the MCAP channel metadata.
    log_time_ns : numpy.ndarray
        int64 log (receive) time of each message.
    sequence : numpy.ndarray
        int64 position of each message among all messages of the bag (file order).
    values : numpy.ndarray or None
        Float64 → float64 data; Clock → int64 clock time in ns; other types None.
    raw : list of bytes or None
        CDR of each message: always for types not decoded in bulk, for all types when
        read with ``keep_raw=True``.
    """

    name: str
    msgtype: str
    offered_qos: str
    log_time_ns: np.ndarray
    sequence: np.ndarray
    values: np.ndarray | None
    raw: list[bytes] | None

    @property
    def count(self) -> int:
        """Number of messages."""
        return len(self.log_time_ns)


@dataclass(frozen=True)
class Damage:
    """What could not be read from a bag.

    Attributes
    ----------
    problems : tuple of str
        One sentence per problem found.
    lost_bytes : int
        Bytes of the MCAP file that could not be used.
    readable_until_ns : int or None
        Latest log time among the recovered messages.
    """

    problems: tuple[str, ...]
    lost_bytes: int
    readable_until_ns: int | None


@dataclass(frozen=True)
class BagContents:
    """A bag as read back.

    Attributes
    ----------
    path : Path
        Bag directory (or the ``.mcap`` file given).
    files : tuple of Path
        MCAP files read.
    topics : dict of str to TopicData
        Per-topic data, in order of channel declaration.
    run_info : dict
        The run's description (``custom_data`` and ``/run_info``).
    damage : Damage or None
        None for an intact, consistent bag.
    """

    path: Path
    files: tuple[Path, ...]
    topics: dict[str, TopicData]
    run_info: dict[str, Any]
    damage: Damage | None = None

    @property
    def message_count(self) -> int:
        """Number of messages over all topics."""
        return sum(topic.count for topic in self.topics.values())


@dataclass
class _Channel:
    """A channel and the per-chunk pieces of its messages, before concatenation."""

    topic: str
    msgtype: str
    offered_qos: str
    times: list[np.ndarray] = field(default_factory=list)
    sequence: list[np.ndarray] = field(default_factory=list)
    values: list[np.ndarray] = field(default_factory=list)
    raw: list[bytes] = field(default_factory=list)


@dataclass
class _FileScan:
    """Everything learnt from one MCAP file."""

    channels: dict[int, _Channel] = field(default_factory=dict)
    schemas: dict[int, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    lost_bytes: int = 0
    rosbag2_metadata: dict[str, Any] | None = None
    next_sequence: int = 0


def _parse(record_type: type, body: memoryview) -> Any:
    """Parse one record body with the mcap library."""
    return record_type.read(ReadDataStream(BytesIO(body)))


def _declare(scan: _FileScan, record: Schema | Channel) -> None:
    """Remember a schema or channel (both appear in chunks and again in the summary)."""
    if isinstance(record, Schema):
        scan.schemas[record.id] = record.name
    elif record.id not in scan.channels:
        scan.channels[record.id] = _Channel(
            record.topic, scan.schemas.get(record.schema_id, ""), record.metadata.get("offered_qos_profiles", "")
        )


def _scan_chunk(scan: _FileScan, chunk: Chunk, keep_raw: bool) -> None:
    """Decode one complete chunk's schemas, channels and messages."""
    data = _DECOMPRESS[chunk.compression](chunk.data, chunk.uncompressed_size)
    starts: list[int] = []
    pos, end = 0, len(data)
    while pos < end:
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        if opcode == Opcode.MESSAGE:
            starts.append(pos)
        elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
            body = memoryview(data)[pos + _RECORD_HEAD.size : pos + _RECORD_HEAD.size + length]
            _declare(scan, _parse(Schema if opcode == Opcode.SCHEMA else Channel, body))
        pos += _RECORD_HEAD.size + length
    if pos != end:
        raise ValueError("records overrun the chunk")
    buf = np.frombuffer(data, dtype=np.uint8)
    offsets = np.asarray(starts, dtype=np.int64)
    lengths = _gather_u64(buf, offsets + 1)
    channel_ids = buf[offsets[:, None] + [9, 10]].copy().view("<u2")[:, 0]
    times = _gather_u64(buf, offsets + _LOG_TIME).astype(np.int64)
    data_offsets = offsets + _RECORD_HEAD.size + _MESSAGE_DATA
    sizes = lengths.astype(np.int64) - _MESSAGE_DATA
    sequence = scan.next_sequence + np.arange(len(offsets), dtype=np.int64)
    scan.next_sequence += len(offsets)
    for cid in np.unique(channel_ids).tolist():
        channel = scan.channels.get(cid)
        if channel is None:
            raise ValueError(f"messages on undeclared channel {cid}")
        mask = channel_ids == cid
        channel.times.append(times[mask])
        channel.sequence.append(sequence[mask])
        decode = _BULK.get(channel.msgtype)
        if decode is not None:
            channel.values.append(decode(buf, data_offsets[mask], sizes[mask]))
        if decode is None or keep_raw:
            channel.raw.extend(data[o : o + s] for o, s in zip(data_offsets[mask].tolist(), sizes[mask].tolist()))


def _gather_u64(buf: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Little-endian uint64 at each offset of a byte buffer."""
    return buf[offsets[:, None] + np.arange(8)].copy().view("<u8")[:, 0]


def _scan_file(path: Path, keep_raw: bool) -> _FileScan:
    """Walk one MCAP file; complete records are used, a truncated tail is reported."""
    data = path.read_bytes()
    if not data.startswith(MAGIC):
        raise BagError(path, "not an MCAP file (no MCAP magic at the start)")
    scan = _FileScan()
    pos, size = len(MAGIC), len(data)
    last_good = pos
    footer = False
    while pos + _RECORD_HEAD.size <= size and not footer:
        opcode, length = _RECORD_HEAD.unpack_from(data, pos)
        end = pos + _RECORD_HEAD.size + length
        if end > size:
            break
        body = memoryview(data)[pos + _RECORD_HEAD.size : end]
        try:
            if opcode == Opcode.CHUNK:
                _scan_chunk(scan, _parse(Chunk, body), keep_raw)
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                _declare(scan, _parse(Schema if opcode == Opcode.SCHEMA else Channel, body))
            elif opcode == Opcode.METADATA:
                record = _parse(Metadata, body)
                if record.name == "rosbag2" and "serialized_metadata" in record.metadata:
                    scan.rosbag2_metadata = yaml.safe_load(record.metadata["serialized_metadata"])
            footer = opcode == Opcode.FOOTER
        except (ValueError, KeyError, IndexError, struct.error, zstandard.ZstdError) as exc:
            scan.problems.append(f"record at byte {pos} (opcode 0x{opcode:02x}) is damaged and was skipped: {exc}")
            scan.lost_bytes += end - pos
        pos = last_good = end
    if not footer:
        scan.problems.append(
            f"{path.name} ends without MCAP summary/footer after byte {last_good} of {size} "
            f"(writer did not close it); {size - last_good} trailing bytes of an unfinished chunk are lost, "
            "and so is whatever the writer still held in memory for its next chunk"
        )
        scan.lost_bytes += size - last_good
    elif data[pos : pos + len(MAGIC)] != MAGIC:
        scan.problems.append(f"{path.name}: footer is not followed by the closing MCAP magic")
    return scan


def _bag_files(path: Path) -> tuple[Path, tuple[Path, ...], dict[str, Any] | None, list[str]]:
    """Resolve a bag path into (bag, MCAP files, metadata.yaml contents, problems)."""
    if not path.exists():
        raise BagError(path, "no such file or directory")
    if path.is_file():
        if path.name == "metadata.yaml":
            path = path.parent
        else:
            return path, (path,), None, []
    meta_path = path / "metadata.yaml"
    if not meta_path.exists():
        files = tuple(sorted(path.glob("*.mcap")))
        if not files:
            raise BagError(path, "not a bag: no metadata.yaml and no .mcap file in this directory")
        return path, files, None, ["metadata.yaml missing (the recorder did not close the bag)"]
    try:
        info = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
        storage = info["storage_identifier"]
        names = info["relative_file_paths"]
    except (yaml.YAMLError, TypeError, KeyError) as exc:
        raise BagError(meta_path, f"not a rosbag2 metadata file ({exc!r})") from None
    if storage != "mcap":
        raise BagError(path, f"storage {storage!r} is not supported, only mcap")
    missing = [name for name in names if not (path / name).exists()]
    if missing:
        raise BagError(path, f"metadata.yaml lists files that do not exist: {missing}")
    return path, tuple(path / name for name in names), info, []


def _count_problems(info: dict[str, Any], topics: dict[str, TopicData]) -> list[str]:
    """Where metadata.yaml's message counts disagree with the file."""
    problems = []
    for entry in info.get("topics_with_message_count") or []:
        name, expected = entry["topic_metadata"]["name"], entry["message_count"]
        found = topics[name].count if name in topics else 0
        if found != expected:
            problems.append(f"metadata.yaml lists {expected} messages on {name}, the file holds {found}")
    return problems


def _topic(channel: _Channel) -> TopicData:
    """Concatenate a channel's per-chunk pieces."""
    def cat(parts: list[np.ndarray], dtype: type) -> np.ndarray:
        return np.concatenate(parts) if parts else np.empty(0, dtype)

    bulk = channel.msgtype in _BULK
    return TopicData(
        name=channel.topic,
        msgtype=channel.msgtype,
        offered_qos=channel.offered_qos,
        log_time_ns=cat(channel.times, np.int64),
        sequence=cat(channel.sequence, np.int64),
        values=cat(channel.values, np.float64 if channel.msgtype == FLOAT64 else np.int64) if bulk else None,
        raw=channel.raw if channel.raw or not bulk else None,
    )


def _run_info(info: dict[str, Any] | None, topics: dict[str, TopicData]) -> dict[str, Any]:
    """Run description: ``/run_info`` completed (and overridden) by ``custom_data``."""
    run_info: dict[str, Any] = {}
    topic = topics.get(RUN_INFO_TOPIC)
    if topic is not None and topic.raw:
        with_text = TYPESTORE.deserialize_cdr(topic.raw[0], STRING)
        run_info.update(json.loads(with_text.data))
    run_info.update(from_custom_data((info or {}).get("custom_data")))
    return run_info


def read_bag(path: str | Path, *, keep_raw: bool = False) -> BagContents:
    """Read a bag directory or ``.mcap`` file.

    Parameters
    ----------
    path : str or Path
        Bag directory (``metadata.yaml`` + ``.mcap``), a directory holding only an
        ``.mcap`` of a killed recorder, or an ``.mcap`` file.
    keep_raw : bool
        Also keep the CDR bytes of bulk-decoded messages (for replay).

    Returns
    -------
    BagContents
        Per-topic data, run description and what (if anything) was damaged.

    Raises
    ------
    BagError
        Not a bag, unsupported storage, or no readable message at all.
    """
    bag, files, info, problems = _bag_files(Path(path))
    channels: dict[str, list[_Channel]] = defaultdict(list)
    lost = 0
    for file in files:
        scan = _scan_file(file, keep_raw)
        problems += scan.problems
        lost += scan.lost_bytes
        info = info or scan.rosbag2_metadata
        for channel in scan.channels.values():
            channels[channel.topic].append(channel)
    merged = {name: _merge(parts) for name, parts in channels.items()}
    topics = {name: _topic(channel) for name, channel in merged.items()}
    if not topics:
        raise BagError(bag, "no complete chunk: nothing could be recovered" if problems else "bag has no topics")
    if info is not None:
        problems += _count_problems(info, topics)
    damage = None
    if problems:
        ends = [int(t.log_time_ns.max()) for t in topics.values() if t.count]
        damage = Damage(tuple(problems), lost, max(ends) if ends else None)
    return BagContents(bag, files, topics, _run_info(info, topics), damage)


def _merge(parts: list[_Channel]) -> _Channel:
    """One channel from the same topic's channels in successive files of a split bag."""
    first = parts[0]
    for other in parts[1:]:
        first.times += other.times
        first.sequence += other.sequence
        first.values += other.values
        first.raw += other.raw
    return first
