"""Write rosbag2 (metadata.yaml v9 + MCAP, zstd chunks) bags: recorded runs and simulations.

rosbags compresses MCAP chunks with zstd when asked for ``CompressionMode.STORAGE``
(what rosbag2 calls a storage-level preset); ``metadata.yaml`` then reports no
file/message compression, as rosbag2 does for compressed MCAP. rosbags closes a chunk
once it holds 1 MiB of uncompressed records (~22 k Float64 messages, ~2.5 s of a 9-topic
1 kHz run); we flush the file after every chunk so that a killed recorder leaves every
closed chunk on disk.
"""

from __future__ import annotations

import json
import re
import struct
import sys
from array import array
from collections import defaultdict
from collections.abc import Iterable, Mapping
from datetime import datetime
from io import BytesIO
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter, PendingChunk

from .cdr import encode_clock, encode_float64
from .errors import BagError
from .msgtypes import AFTER_THE_STEP, CLOCK, CLOCK_TOPIC, FLOAT64, RUN_INFO_TOPIC, STRING, TYPESTORE, message_type
from .qos import LATCHED_QOS, LOOP_QOS
from .runinfo import build_run_info, to_custom_data

DEFAULT_ROOT = Path("bags")


_MESSAGE_RECORD = struct.Struct("<BQHIQQ")
"""MCAP Message record header: opcode 0x05, record length, channel id, sequence, log and
publish time (the layout rosbags' ``McapWriter.write`` produces field by field)."""
_MESSAGE_FIELDS = _MESSAGE_RECORD.size - 9   # the record length counts all but opcode and length


def _pending_chunk() -> PendingChunk:
    """An empty chunk whose message index per channel is a flat uint64 array (log time, offset, …)."""
    return PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(lambda: array("Q")))


class _FlushingMcapWriter(McapWriter):
    """rosbags' MCAP storage with a lean message path, flushing each finished chunk to the OS.

    The file is byte for byte what rosbags writes (a test compares them); only the Python
    work differs. rosbags builds each Message record in a fresh BytesIO with five small
    writes and keeps the message index as a list of tuples that it writes entry by entry
    when the chunk closes. Here the record header is one ``struct.pack`` and the index a
    flat uint64 array written at once: 1.1 µs instead of 3.5 µs per message, 5 ms instead
    of 17 ms per 1 MiB chunk (12 Float64 topics, measured on the 2-core machine of the
    README). In a recorder the 17 ms, every ~2.5 s, showed as gaps of 25–58 ms in the log
    times of every topic.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.chunk = _pending_chunk()

    def write_many(self, records: Iterable[tuple[int, Connection, bytes | memoryview]]) -> None:
        """Append (log time, connection, CDR) records in order; one loop with local names,
        since a recorder calls it for every batch of 9 000 messages/s."""
        chunk = self.chunk
        bio, msgs, stats = chunk.bio, chunk.msgs, self.channel_stats
        put, tell, pack = bio.write, bio.tell, _MESSAGE_RECORD.pack
        first, last = chunk.message_start_time, chunk.message_end_time
        for timestamp, connection, data in records:
            cid = connection.id
            if timestamp < first:
                first = timestamp
            if timestamp > last:
                last = timestamp
            stats[cid] += 1
            index = msgs[cid]
            index.append(timestamp)
            index.append(tell())
            put(pack(0x05, _MESSAGE_FIELDS + len(data), cid, 0, timestamp, timestamp))
            put(data)
            if tell() > 2**20:
                self._end_chunk_times(first, last)
                self.close_chunk()
                chunk = self.chunk
                bio, msgs = chunk.bio, chunk.msgs
                put, tell = bio.write, bio.tell
                first, last = chunk.message_start_time, chunk.message_end_time
        self._end_chunk_times(first, last)

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        self.write_many(((timestamp, connection, data),))

    def _end_chunk_times(self, first: int, last: int) -> None:
        chunk = self.chunk
        chunk.message_start_time, chunk.message_end_time = first, last
        if first < self.message_start_time:
            self.message_start_time = first
        if last > self.message_end_time:
            self.message_end_time = last

    def close_chunk(self) -> None:
        """Write the pending chunk, its message indexes and its chunk index (the records of
        rosbags' ``close_chunk``, same bytes); flush the file so a killed recorder leaves it."""
        chunk, out, compression = self.chunk, self.bio, self.compression.encode()
        raw = chunk.bio.getvalue()
        compressed = self.compressor(raw)
        name = struct.pack("<I", len(compression)) + compression
        body = (struct.pack("<QQQI", chunk.message_start_time, chunk.message_end_time, len(raw), 0)
                + name + struct.pack("<Q", len(compressed)))
        chunk_start = out.tell()
        out.write(struct.pack("<BQ", 0x06, len(body) + len(compressed)))
        out.write(body)
        out.write(compressed)
        chunk_end = out.tell()
        offsets = []
        for cid, index in chunk.msgs.items():
            offsets.append((cid, out.tell()))
            if sys.byteorder == "big":   # MCAP is little-endian
                index.byteswap()
            entries = index.tobytes()
            out.write(struct.pack("<BQHI", 0x07, 6 + len(entries), cid, len(entries)))
            out.write(entries)
        index = BytesIO()
        index.write(struct.pack("<QQQQI", chunk.message_start_time, chunk.message_end_time,
                                chunk_start, chunk_end - chunk_start, 10 * len(offsets)))
        for cid, offset in offsets:
            index.write(struct.pack("<HQ", cid, offset))
        index.write(struct.pack("<Q", out.tell() - chunk_end) + name
                    + struct.pack("<QQ", len(compressed), len(raw)))
        self.chunks.append(index)
        self.chunk = _pending_chunk()
        out.flush()


class _Rosbag2Writer(Writer):
    """rosbags ``Writer`` whose MCAP storage is :class:`_FlushingMcapWriter`.

    ``write_many`` skips rosbags' per-message ``connection in self.connections``, a dataclass
    comparison against every registered topic (connections only come from
    :meth:`BagWriter.add_topic`), and leaves the per-topic counts and the time span to the
    storage, which keeps them anyway. Chunk compression (``CompressionMode.STORAGE``) is the only
    mode used, so no per-message compression either.
    """

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _FlushingMcapWriter}

    def write_many(self, records: Iterable[tuple[int, Connection, bytes | memoryview]]) -> None:
        self.storage.write_many(records)

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        self.storage.write_many(((timestamp, connection, data),))

    def close(self) -> None:
        # The storage counted every message and its time span; rosbags' metadata.yaml reads
        # these, which its own write() keeps per message.
        storage = self.storage
        self.counts = {cid: storage.channel_stats.get(cid, 0) for cid in self.counts}
        if any(self.counts.values()):
            self.min_timestamp, self.max_timestamp = storage.message_start_time, storage.message_end_time
        super().close()


def default_bag_path(run_name: str | None = None, root: Path = DEFAULT_ROOT) -> Path:
    """Default folder of a run's bag: ``<root>/<run-name>/``.

    Parameters
    ----------
    run_name : str, optional
        Name of the run; default ``run_YYYYmmdd_HHMMSS`` (local time).
    root : Path
        Parent folder, ``bags`` by default.

    Returns
    -------
    Path
        Bag directory (not created).
    """
    name = run_name or datetime.now().strftime("run_%Y%m%d_%H%M%S")
    if not re.fullmatch(r"[\w.-]+", name):
        raise ValueError(f"run name {name!r} must be letters, digits, '_', '-' or '.'")
    return root / name


class BagWriter:
    """A rosbag2 MCAP bag being written; use as a context manager.

    Parameters
    ----------
    path : Path
        Bag directory to create; it must not exist.
    metadata : Mapping
        Run description (see :func:`~hysteresis_control.bag.runinfo.build_run_info`).
    ts : float, optional
        Sample time in seconds, stored with the description.

    Raises
    ------
    BagError
        ``path`` exists already.
    """

    def __init__(self, path: Path, metadata: Mapping[str, Any], ts: float | None = None,
                 start_ns: int = 0) -> None:
        self.path = Path(path)
        self.start_ns = int(start_ns)
        if self.path.exists():
            raise BagError(self.path, "exists already; bags are never overwritten, choose a new run name")
        self.run_info = build_run_info(metadata, ts)
        self._writer = _Rosbag2Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for key, value in to_custom_data(self.run_info).items():
            self._writer.set_custom_data(key, value)

    def __enter__(self) -> BagWriter:
        """Create the bag directory and write ``/run_info`` first."""
        self._writer.open()
        info = self.add_topic(RUN_INFO_TOPIC, STRING, LATCHED_QOS)
        text = TYPESTORE.types[STRING](data=json.dumps(self.run_info, sort_keys=True))
        self.write(info, self.start_ns, TYPESTORE.serialize_cdr(text, STRING).tobytes())
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Close the bag (metadata.yaml, MCAP summary), also after an exception."""
        self.close()

    def add_topic(self, topic: str, msgtype: str = FLOAT64, qos: Qos = LOOP_QOS) -> Connection:
        """Register a topic.

        Parameters
        ----------
        topic : str
            Fully qualified topic name.
        msgtype : str
            ROS type name.
        qos : rosbags.interfaces.Qos
            Offered QoS profile recorded in the topic metadata.

        Returns
        -------
        rosbags.interfaces.Connection
            Handle for :meth:`write`.
        """
        mtype = message_type(msgtype)
        return self._writer.add_connection(
            topic, msgtype, msgdef=mtype.msgdef, rihs01=mtype.rihs01, offered_qos_profiles=[qos]
        )

    def write(self, connection: Connection, stamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message.

        Parameters
        ----------
        connection : rosbags.interfaces.Connection
            From :meth:`add_topic`.
        stamp_ns : int
            Receive/log time in nanoseconds.
        data : bytes
            CDR message, written as-is.
        """
        self._writer.write(connection, stamp_ns, data)

    def write_many(self, records: Iterable[tuple[int, Connection, bytes]]) -> None:
        """Append (stamp in ns, connection, CDR) records in order: :meth:`write` for a batch,
        without a Python call per message."""
        self._writer.write_many(records)

    def close(self) -> None:
        """Finish the file; safe to call twice."""
        if self._writer.storage is not None:
            self._writer.close()


def write_trajectory(
    path: Path, trajectory: Mapping[str, np.ndarray], ts: float, metadata: Mapping[str, Any]
) -> Path:
    """Write an in-process simulation in the format of a recorded lock-step run.

    Each key except ``"t"`` becomes the Float64 topic ``/<key>``; ``/clock`` carries the
    step time. Message k is stamped ``k * ts`` (ns), or on the topics of
    :data:`~hysteresis_control.bag.msgtypes.AFTER_THE_STEP` with the next step's clock (the
    last clock for the last message), as a recorded lock-step run stamps them. Step by step
    the order is ``/clock`` then the topics in the mapping's order, so the file is in time
    order within each topic (readers that merge topics sort by time: rosbag2, rosbags, ours).

    Parameters
    ----------
    path : Path
        Bag directory to create (must not exist).
    trajectory : Mapping of str to numpy.ndarray
        Equal-length 1-D float64 arrays keyed by relative topic name, plus optional ``"t"``.
    ts : float
        Sample time in seconds.
    metadata : Mapping
        Run description stored in the bag.

    Returns
    -------
    Path
        The bag directory.

    Raises
    ------
    BagError
        ``path`` exists already.
    ValueError
        Arrays of different lengths.
    """
    signals = {name: np.asarray(values, dtype=np.float64) for name, values in trajectory.items() if name != "t"}
    lengths = {len(values) for values in signals.values()}
    if len(lengths) > 1:
        raise ValueError(f"trajectory arrays differ in length: { {k: len(v) for k, v in signals.items()} }")
    steps = lengths.pop() if lengths else 0
    # Integer ns from the step index, not from t: k*ts in float would drift off the grid.
    stamps = (np.arange(steps, dtype=np.int64) * round(ts * 1e9)).tolist()
    with BagWriter(path, metadata, ts) as bag:
        clock = bag.add_topic(CLOCK_TOPIC, CLOCK)
        topics = [(bag.add_topic("/" + name.lstrip("/")), encode_float64(values),
                   stamps[1:] + stamps[-1:] if name.lstrip("/") in AFTER_THE_STEP else stamps)
                  for name, values in signals.items()]
        bag.write_many(record for k, stamp in enumerate(stamps)
                       for record in ((stamp, clock, encode_clock(stamp)),
                                      *((at[k], connection, messages[k]) for connection, messages, at in topics)))
    return Path(path)
