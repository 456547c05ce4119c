"""Read a rosbag2 MCAP bag (intact or cut short) into per-topic numpy arrays.

One code path serves intact bags and bags of a killed recorder: mcap's
:class:`~mcap.stream_reader.StreamReader` reads the file from the start, every record it
yields is used, and where it stops before the footer (it raises on a cut-off record) the
bag is reported as damaged, with what was lost, instead of failing. Float64 and Clock
payloads are decoded in bulk with numpy (:mod:`~hysteresis_control.bag.cdr`); other types
keep their CDR bytes.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
import zstandard
from mcap.exceptions import InvalidMagic, McapError
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from ..topics import CLOCK, FLOAT64, RUN_INFO_TOPIC, STRING
from .cdr import decode_clock, decode_float64
from .errors import BagError
from .msgtypes import TYPESTORE
from .runinfo import from_custom_data

MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes an MCAP file starts and ends with."""
_BULK = {FLOAT64: decode_float64, CLOCK: decode_clock}
CUT_OFF = (McapError, ValueError, EOFError, struct.error, zstandard.ZstdError, RuntimeError)
"""What mcap's readers raise on a file that ends inside a record (or holds a damaged one)."""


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
    """A channel and its messages in file order, before decoding."""

    topic: str
    msgtype: str
    offered_qos: str
    times: list[int] = field(default_factory=list)
    sequence: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)


@dataclass
class _FileScan:
    """Everything learnt from one MCAP file."""

    channels: dict[int, _Channel] = field(default_factory=dict)
    schemas: dict[int, str] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    lost_bytes: int = 0
    rosbag2_metadata: dict[str, Any] | None = None


def _declare(scan: _FileScan, record: Schema | Channel) -> None:
    """Remember a schema or channel (both appear in chunks and again in the summary)."""
    if isinstance(record, Schema):
        scan.schemas[record.id] = record.name
    elif record.id not in scan.channels:
        scan.channels[record.id] = _Channel(
            record.topic, scan.schemas.get(record.schema_id, ""),
            record.metadata.get("offered_qos_profiles", ""))


def _scan_file(path: Path, first_sequence: int) -> _FileScan:
    """Read one MCAP file with mcap's stream reader; a cut-off tail is reported, not raised.

    ``first_sequence`` numbers the file's first message (files of one bag count on).
    """
    scan = _FileScan()
    footer, good, sequence = False, 0, first_sequence
    with path.open("rb") as file:
        if file.read(len(MAGIC)) != MAGIC:
            raise BagError(path, "not an MCAP file (no MCAP magic at the start)")
        file.seek(0)
        try:
            for record in StreamReader(file).records:
                if type(record) is Message:
                    channel = scan.channels[record.channel_id]
                    channel.times.append(record.log_time)
                    channel.sequence.append(sequence)
                    channel.data.append(record.data)
                    sequence += 1
                    continue
                good = file.tell()
                if isinstance(record, (Schema, Channel)):
                    _declare(scan, record)
                elif isinstance(record, Metadata) and record.name == "rosbag2":
                    scan.rosbag2_metadata = yaml.safe_load(record.metadata["serialized_metadata"])
                footer = footer or isinstance(record, Footer)
        except InvalidMagic:   # the closing one: the opening one was checked above
            scan.problems.append(f"{path.name}: footer is not followed by the closing MCAP magic")
        except KeyError as exc:
            raise BagError(path, f"message on undeclared channel {exc}") from None
        except CUT_OFF as exc:
            size = path.stat().st_size
            scan.problems.append(
                f"{path.name} ends without MCAP summary/footer after byte {good} of {size} "
                f"(the writer did not close it; {type(exc).__name__}); {size - good} trailing "
                "bytes of an unfinished chunk are lost, and so is whatever the writer still held "
                "in memory for its next chunk")
            scan.lost_bytes = size - good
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
            problems.append(f"metadata.yaml lists {expected} messages on {name}, "
                            f"the file holds {found}")
    return problems


def _topic(channel: _Channel, keep_raw: bool) -> TopicData:
    """Decode a channel's messages: in bulk for Float64 and Clock, else kept as CDR."""
    decode = _BULK.get(channel.msgtype)
    values = decode(channel.data) if decode is not None and channel.data else None
    if decode is not None and values is None:
        values = np.empty(0, np.float64 if channel.msgtype == FLOAT64 else np.int64)
    return TopicData(
        name=channel.topic,
        msgtype=channel.msgtype,
        offered_qos=channel.offered_qos,
        log_time_ns=np.asarray(channel.times, dtype=np.int64),
        sequence=np.asarray(channel.sequence, dtype=np.int64),
        values=values,
        raw=channel.data if decode is None or keep_raw else None,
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
    channels: dict[str, _Channel] = {}
    lost = sequence = 0
    for file in files:
        scan = _scan_file(file, sequence)
        problems += scan.problems
        lost += scan.lost_bytes
        info = info or scan.rosbag2_metadata
        for channel in scan.channels.values():
            _merge_into(channels, channel)
            sequence += len(channel.times)
    topics = {name: _topic(channel, keep_raw) for name, channel in channels.items()}
    if not topics:
        raise BagError(bag, "no complete chunk: nothing could be recovered" if problems
                       else "bag has no topics")
    if info is not None:
        problems += _count_problems(info, topics)
    damage = None
    if problems:
        ends = [int(t.log_time_ns.max()) for t in topics.values() if t.count]
        damage = Damage(tuple(problems), lost, max(ends) if ends else None)
    return BagContents(bag, files, topics, _run_info(info, topics), damage)


def _merge_into(channels: dict[str, _Channel], channel: _Channel) -> None:
    """Add a file's channel to the bag's: successive files of one topic follow each other."""
    known = channels.setdefault(channel.topic, channel)
    if known is not channel:
        known.times += channel.times
        known.sequence += channel.sequence
        known.data += channel.data
