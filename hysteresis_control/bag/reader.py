"""Read a rosbag2 MCAP bag (complete or cut short) into per-topic numpy arrays.

Two public readers, one result. A complete bag (``metadata.yaml``, MCAP summary and
footer) is read through rosbags' :class:`~rosbags.highlevel.AnyReader`, which walks the
chunk index and is the faster of the two (about half the time per message of mcap's
stream reader); a large one can be read by several processes at once, each a window of
its time span (``read_bag(..., processes=2)``, as ``inspect`` does). A bag that rosbags
refuses, a lone ``.mcap`` and the folder of a killed recorder are read with mcap's
:class:`~mcap.stream_reader.StreamReader` from the start: every record it yields is used,
and where it stops before the footer (it raises on a cut-off record) the bag is reported
as damaged, with what was lost, instead of failing. Float64 and Clock payloads are
decoded in bulk with numpy (:mod:`~hysteresis_control.bag.cdr`); other types keep their
CDR bytes.
"""

from __future__ import annotations

import gc
import json
import multiprocessing
import os
import struct
from collections.abc import Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from operator import attrgetter, itemgetter
from pathlib import Path
from typing import Any

import numpy as np
import yaml
import zstandard
from mcap.exceptions import InvalidMagic, McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from ..topics import CLOCK, FLOAT64, RUN_INFO_TOPIC, STRING
from .cdr import decode_clock, decode_float64
from .errors import BagError
from .metadata import qos_profile
from .runinfo import from_custom_data

MAGIC = b"\x89MCAP0\r\n"
"""The 8 bytes an MCAP file starts and ends with (the spec's magic)."""
_BULK = {FLOAT64: decode_float64, CLOCK: decode_clock}
CUT_OFF = (McapError, ValueError, EOFError, struct.error, zstandard.ZstdError, RuntimeError)
"""What mcap's readers raise on a file that ends inside a record (or holds a damaged one)."""
REFUSED = (AnyReaderError, ReaderError, *CUT_OFF)
"""What rosbags' reader raises on a bag it cannot read whole (read as damaged instead); and
:func:`_refused_chunk`."""
SPLIT_MESSAGES = 100_000
"""Messages per process at least when a complete bag is read by several
(:func:`_read_complete`): a second process costs about 0.1 s of CPU (its start, its own
opening of the bag, the chunk both read at the border), about what it saves in wall time
on this many messages."""


def _refused_chunk(exc: BaseException) -> bool:
    """A chunk rosbags could not decompress: the ``ZstdError`` of its zstd module, which is
    ``compression.zstd`` from Python 3.14 and the ``backports.zstd`` package before. Told by
    name, so that neither becomes a dependency of ours."""
    return type(exc).__name__ == "ZstdError"


def _load_yaml(text: str) -> Any:
    """``yaml.safe_load`` through libyaml where PyYAML was built with it: a run's
    ``metadata.yaml`` loads in 3 ms instead of 26."""
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


@dataclass(frozen=True)
class TopicData:
    """All messages of one topic, in log-time order (the file's order among equal stamps).

    Attributes
    ----------
    name : str
        Topic name as recorded.
    msgtype : str
        ROS type name.
    offered_qos : list of dict
        Offered QoS profiles, as rosbag2 stores them
        (:func:`~hysteresis_control.bag.metadata.qos_profile`).
    log_time_ns : numpy.ndarray
        int64 log (receive) time of each message.
    sequence : numpy.ndarray
        int64 position of each message among all messages of the bag in that order, the
        order in which rosbags (and ``ros2 bag play``) deliver them.
    values : numpy.ndarray or None
        Float64 → float64 data; Clock → int64 clock time in ns; other types None.
    raw : list of bytes or None
        CDR of each message: always for types not decoded in bulk, for all types when
        read with ``keep_raw=True``.
    """

    name: str
    msgtype: str
    offered_qos: list[dict[str, Any]]
    log_time_ns: np.ndarray
    sequence: np.ndarray
    values: np.ndarray | None
    raw: list[bytes] | None

    @property
    def count(self) -> int:
        """Number of messages."""
        return len(self.log_time_ns)

    @property
    def base_name(self) -> str:
        """The name's last component (``/stage1/y`` → ``y``): the loop topic it carries
        under whatever namespace the run was in."""
        return self.name.rsplit("/", 1)[-1]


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
    """A channel and its messages: ``times`` and ``sequence`` are lists as the stream
    reader appends to them, int64 arrays from :func:`_read_window`, which also decodes
    ``values`` (:func:`_decode`)."""

    topic: str
    msgtype: str
    msgdef: str
    offered_qos: list[dict[str, Any]]
    times: list[int] | np.ndarray = field(default_factory=list)
    sequence: list[int] | np.ndarray = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)
    values: np.ndarray | None = None

    def extend(self, other: _Channel) -> None:
        """Append the messages of the same topic from a later file."""
        self.times += other.times
        self.sequence += other.sequence
        self.data += other.data


@dataclass
class _Scan:
    """Everything learnt from the MCAP files of a bag."""

    channels: dict[str, _Channel] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)
    lost_bytes: int = 0
    rosbag2_metadata: dict[str, Any] | None = None


@contextmanager
def _without_cyclic_gc() -> Iterator[None]:
    """Pause the cyclic garbage collector while a bag is read: the readers make a few
    objects per message and no reference cycles, yet the collector's passes over those
    held (a chunk's worth by rosbags, the whole window by :func:`_read_window`) cost a
    fifth of the read (about 0.5 s of a 60-s run's 2.5 s)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _read_window(bag: Path, start: int | None, stop: int | None,
                 keep_raw: bool) -> dict[str, _Channel]:
    """The messages of a complete bag with log time in [``start``, ``stop``) (None: no
    bound), read with rosbags' ``AnyReader`` in log-time order, per topic, decoded
    (:func:`_decode`): in the process that reads them, whence a few arrays cost far less
    to send back than a list of messages.

    ``sequence`` counts from the window's first message. Raises one of :data:`REFUSED`
    when rosbags cannot read the bag whole.
    """
    channels: dict[str, _Channel] = {}
    ids: dict[str, list[int]] = {}
    with _without_cyclic_gc(), AnyReader([bag]) as reader:
        for connection in reader.connections:
            channels.setdefault(connection.topic, _Channel(
                connection.topic, connection.msgtype, connection.msgdef.data,
                [qos_profile(qos) for qos in connection.ext.offered_qos_profiles]))
            ids.setdefault(connection.topic, []).append(connection.id)
        messages = list(reader.messages(start=start, stop=stop))
        # Grouped into arrays by numpy and the C loops of map: a Python loop appending to
        # lists, turned into arrays afterwards, costs 0.1 s more on a 60-s run.
        count = len(messages)
        owner = np.fromiter(map(attrgetter("id"), map(itemgetter(0), messages)), np.int64, count)
        times = np.fromiter(map(itemgetter(1), messages), np.int64, count)
        for topic, channel in channels.items():
            where = np.flatnonzero(np.isin(owner, ids[topic]))
            channel.times, channel.sequence = times[where], where
            channel.data = list(map(itemgetter(2), map(messages.__getitem__, where.tolist())))
            _decode(channel, keep_raw)
    return channels


def _read_complete(bag: Path, info: dict[str, Any], processes: int, keep_raw: bool) -> _Scan:
    """Read a complete bag with rosbags' ``AnyReader``, in log-time order, in up to
    ``processes`` windows of its time span at once (:func:`_windows`).

    rosbags parses every message in Python (about 2.5 µs each), which no use of its
    public API makes cheaper, so a large bag's wall time shrinks only by reading parts of
    it side by side. The other windows go to forked processes, which start with this
    process's imports (a spawned one would repeat them: 0.3 s); forking is safe only in a
    process without threads that could hold a lock, hence ``processes`` is the caller's
    choice (:func:`read_bag`).

    Raises one of :data:`REFUSED` when rosbags cannot read the bag whole.
    """
    windows = _windows(info, processes)
    if len(windows) == 1:
        return _Scan(channels=_read_window(bag, *windows[0], keep_raw))
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(len(windows) - 1, mp_context=context) as pool:
        others = [pool.submit(_read_window, bag, *window, keep_raw) for window in windows[:-1]]
        last = _read_window(bag, *windows[-1], keep_raw)
        parts = [other.result() for other in others] + [last]
    channels = parts[0]
    for part in parts[1:]:
        offset = sum(len(channel.times) for channel in channels.values())   # the parts before
        for topic, channel in channels.items():
            rest = part[topic]
            channel.times = np.concatenate([channel.times, rest.times])
            channel.sequence = np.concatenate([channel.sequence, rest.sequence + offset])
            channel.data += rest.data
            if channel.values is not None:
                channel.values = np.concatenate([channel.values, rest.values])
    return _Scan(channels=channels)


def _windows(info: dict[str, Any], processes: int) -> list[tuple[int | None, int | None]]:
    """Consecutive log-time windows that cover a bag, one per process: equal parts of
    the time span ``info`` (its ``metadata.yaml``) gives, as many as ``processes``, the
    CPUs this process may use and the bag's size (:data:`SPLIT_MESSAGES`) allow; the
    first is open to the left and the last to the right, so that a ``metadata.yaml``
    that disagrees with the file loses no message."""
    try:
        count = int(info["message_count"])
        start = int(info["starting_time"]["nanoseconds_since_epoch"])
        duration = int(info["duration"]["nanoseconds"])
    except (KeyError, TypeError, ValueError):
        count = start = duration = 0
    parts = max(1, min(processes, len(os.sched_getaffinity(0)), count // SPLIT_MESSAGES))
    bounds = [start + duration * k // parts for k in range(1, parts)]
    return list(zip([None, *bounds], [*bounds, None]))


def _stream_file(path: Path, scan: _Scan, first_sequence: int) -> int:
    """Add one MCAP file to ``scan`` with mcap's stream reader, in file order; a cut-off
    tail is reported, not raised.

    ``first_sequence`` numbers the file's first message (files of one bag count on);
    returns the number after its last.
    """
    channels: dict[int, _Channel] = {}
    schemas: dict[int, Schema] = {}
    good, sequence = 0, first_sequence
    with path.open("rb") as file:
        # Sniffed here: on a file shorter than the magic mcap raises a bare struct.error.
        if file.read(len(MAGIC)) != MAGIC:
            raise BagError(path, "not an MCAP file (no MCAP magic at the start)")
        file.seek(0)
        try:
            for record in StreamReader(file).records:
                if type(record) is Message:
                    channel = channels[record.channel_id]
                    channel.times.append(record.log_time)
                    channel.sequence.append(sequence)
                    channel.data.append(record.data)
                    sequence += 1
                    continue
                good = file.tell()
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel) and record.id not in channels:
                    # Channels come in the data section and again in the summary.
                    schema = schemas.get(record.schema_id)
                    channels[record.id] = _Channel(
                        record.topic, schema.name if schema else "",
                        schema.data.decode() if schema else "",
                        _load_yaml(record.metadata.get("offered_qos_profiles", "")) or [])
                elif isinstance(record, Metadata) and record.name == "rosbag2":
                    scan.rosbag2_metadata = _load_yaml(record.metadata["serialized_metadata"])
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
            scan.lost_bytes += size - good
    for channel in channels.values():
        known = scan.channels.setdefault(channel.topic, channel)
        if known is not channel:
            known.extend(channel)
    return sequence


def _stream(files: Iterable[Path]) -> _Scan:
    """Read every MCAP file of a bag with mcap's stream reader (see :func:`_stream_file`),
    then put the messages in the order :func:`_read_complete` gives them."""
    scan, sequence = _Scan(), 0
    with _without_cyclic_gc():
        for file in files:
            sequence = _stream_file(file, scan, sequence)
    _into_log_time_order(list(scan.channels.values()))
    return scan


def _into_log_time_order(channels: list[_Channel]) -> None:
    """Renumber messages numbered in file order by log time, the file's order among equal
    stamps (a lock-step bag stamps ``v`` of step k at k + 1 but writes it with step k)."""
    if not channels:
        return
    times = np.concatenate([np.asarray(c.times, dtype=np.int64) for c in channels])
    in_file = np.concatenate([np.asarray(c.sequence, dtype=np.int64) for c in channels])
    rank = np.empty_like(in_file)
    rank[np.lexsort((in_file, times))] = np.arange(len(rank))
    start = 0
    for channel in channels:
        ranks = rank[start:start + len(channel.times)]
        start += len(channel.times)
        if np.any(ranks[1:] < ranks[:-1]):   # this topic's stamps go back somewhere in the file
            order = np.argsort(ranks, kind="stable")
            channel.times = [channel.times[i] for i in order.tolist()]
            channel.data = [channel.data[i] for i in order.tolist()]
            ranks = ranks[order]
        channel.sequence = ranks.tolist()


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
        info = _load_yaml(meta_path.read_text())["rosbag2_bagfile_information"]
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


def _decode(channel: _Channel, keep_raw: bool) -> None:
    """Decode a channel's Float64 or Clock messages in bulk into ``values`` (once), and
    drop their CDR unless ``keep_raw``; other types keep only their CDR."""
    decode = _BULK.get(channel.msgtype)
    if decode is None or channel.values is not None:
        return
    channel.values = decode(channel.data) if channel.data else np.empty(
        0, np.float64 if channel.msgtype == FLOAT64 else np.int64)
    if not keep_raw:
        channel.data = []


def _topic(channel: _Channel, keep_raw: bool) -> TopicData:
    """A channel's messages as read back (:func:`_decode`)."""
    _decode(channel, keep_raw)
    return TopicData(
        name=channel.topic,
        msgtype=channel.msgtype,
        offered_qos=channel.offered_qos,
        log_time_ns=np.asarray(channel.times, dtype=np.int64),
        sequence=np.asarray(channel.sequence, dtype=np.int64),
        values=channel.values,
        raw=channel.data if channel.values is None or keep_raw else None,
    )


def _run_info(info: dict[str, Any] | None, channels: dict[str, _Channel]) -> dict[str, Any]:
    """Run description: ``/run_info`` completed (and overridden) by ``custom_data``.

    ``/run_info`` is deserialized with the bag's own definition of its type, as rosbags'
    ``AnyReader`` does, so reading a bag needs no store of ROS message types.
    """
    run_info: dict[str, Any] = {}
    channel = channels.get(RUN_INFO_TOPIC)
    if channel is not None and channel.data and channel.msgtype == STRING:
        typestore = get_typestore(Stores.EMPTY)
        typestore.register(get_types_from_msg(channel.msgdef, STRING))
        run_info.update(json.loads(typestore.deserialize_cdr(channel.data[0], STRING).data))
    run_info.update(from_custom_data((info or {}).get("custom_data")))
    return run_info


def read_bag(path: str | Path, *, keep_raw: bool = False, processes: int = 1) -> BagContents:
    """Read a bag directory or ``.mcap`` file.

    Parameters
    ----------
    path : str or Path
        Bag directory (``metadata.yaml`` + ``.mcap``), a directory holding only an
        ``.mcap`` of a killed recorder, or an ``.mcap`` file.
    keep_raw : bool
        Also keep the CDR bytes of bulk-decoded messages (for replay).
    processes : int
        Read a large complete bag by up to this many processes at once, the others
        forked from this one: for a command that runs in a process of its own, not for a
        process with threads of its own (a node).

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
    scan = None
    if info is not None:
        try:
            scan = _read_complete(bag, info, processes, keep_raw)
        except REFUSED:
            pass   # damaged: the stream reader below says how
        except Exception as exc:
            if not _refused_chunk(exc):
                raise
    if scan is None:
        scan = _stream(files)
    problems += scan.problems
    info = info or scan.rosbag2_metadata
    topics = {name: _topic(channel, keep_raw) for name, channel in scan.channels.items()}
    if not topics:
        raise BagError(bag, "no complete chunk: nothing could be recovered" if problems
                       else "bag has no topics")
    if info is not None:
        problems += _count_problems(info, topics)
    damage = None
    if problems:
        ends = [int(t.log_time_ns.max()) for t in topics.values() if t.count]
        damage = Damage(tuple(problems), scan.lost_bytes, max(ends) if ends else None)
    return BagContents(bag, files, topics, _run_info(info, scan.channels), damage)
