"""Write rosbag2 bags (metadata.yaml v9 + one zstd-chunked MCAP file) through mcap's public writer.

The MCAP file is what rosbag2's MCAP storage writes: profile ``ros2``, one ``ros2msg``
schema per type, ``cdr`` channels whose metadata carry the offered QoS profiles and the
type hash, a ``rosbag2`` metadata record repeating ``metadata.yaml``, and the summary
(chunk indexes, statistics). Chunks close at :data:`CHUNK_SIZE` bytes, or earlier on
:meth:`BagWriter.flush`, which a recorder calls on time so that a killed recorder leaves
every message older than its bound on disk (see :mod:`hysteresis_control.bag.repair`).
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from hysteresis_control import __version__

from ..topics import (
    AFTER_THE_STEP,
    CLOCK,
    CLOCK_TOPIC,
    FLOAT64,
    LATCHED_QOS,
    LOOP_QOS,
    RUN_INFO_TOPIC,
    STRING,
    TopicQos,
)
from .cdr import encode_clock, encode_float64
from .errors import BagError
from .metadata import TopicCount, bag_metadata, metadata_yaml, qos_profile, qos_yaml
from .msgtypes import TYPESTORE, message_type
from .runinfo import build_run_info, to_custom_data

DEFAULT_ROOT = Path("bags")
CHUNK_SIZE = 1024 * 1024
"""Uncompressed bytes after which a chunk closes (rosbag2's default, ~24 k Float64 messages)."""


@dataclass(frozen=True)
class BagTopic:
    """A topic registered in a bag being written.

    Attributes
    ----------
    channel_id : int
        MCAP channel id.
    name : str
        Fully qualified topic name.
    msgtype : str
        ROS type name.
    qos_profiles : list of dict
        Offered QoS profiles recorded with it (as in ``metadata.yaml``).
    """

    channel_id: int
    name: str
    msgtype: str
    qos_profiles: list[dict[str, Any]]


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
    start_ns : int
        Stamp of the ``/run_info`` message (the start of the run).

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
            raise BagError(self.path, "exists already; bags are never overwritten, "
                                      "choose a new run name")
        self.run_info = build_run_info(metadata, ts)
        self.file_name = f"{self.path.name}_0.mcap"
        self.topics: list[BagTopic] = []
        self.counts: dict[int, int] = {}
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self._schemas: dict[str, int] = {}
        self._file: Any = None
        self._mcap: McapWriter | None = None

    def __enter__(self) -> BagWriter:
        """Create the bag directory and write ``/run_info`` first."""
        self.path.mkdir(parents=True)
        self._file = open(self.path / self.file_name, "wb")  # noqa: SIM115 - closed in close()
        self._mcap = McapWriter(self._file, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD)
        self._mcap.start(profile="ros2", library=f"hysteresis_control-{__version__}")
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

    def add_topic(self, topic: str, msgtype: str = FLOAT64,
                  qos: TopicQos | list[dict[str, Any]] = LOOP_QOS) -> BagTopic:
        """Register a topic.

        Parameters
        ----------
        topic : str
            Fully qualified topic name.
        msgtype : str
            ROS type name.
        qos : hysteresis_control.topics.TopicQos or list of dict
            Offered QoS profile recorded in the topic metadata, or the profiles as a
            recovered bag lists them.

        Returns
        -------
        BagTopic
            Handle for :meth:`write`.
        """
        mtype = message_type(msgtype)
        profiles = [qos_profile(qos.to_rosbags())] if isinstance(qos, TopicQos) else list(qos)
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._mcap.register_schema(msgtype, "ros2msg",
                                                                mtype.msgdef.encode())
        channel_id = self._mcap.register_channel(
            topic, "cdr", self._schemas[msgtype],
            {"offered_qos_profiles": qos_yaml(profiles), "topic_type_hash": mtype.rihs01})
        handle = BagTopic(channel_id, topic, msgtype, profiles)
        self.topics.append(handle)
        self.counts[channel_id] = 0
        return handle

    def write(self, topic: BagTopic, stamp_ns: int, data: bytes) -> None:
        """Append one serialized (CDR) message.

        Parameters
        ----------
        topic : BagTopic
            From :meth:`add_topic`.
        stamp_ns : int
            Log time in nanoseconds.
        data : bytes
            CDR message, written as-is.
        """
        self.write_many(((stamp_ns, topic, data),))

    def write_many(self, records: Iterable[tuple[int, BagTopic, bytes]]) -> None:
        """Append (stamp in ns, topic, CDR) records in order, with one Python loop for a batch.

        Parameters
        ----------
        records : iterable of (int, BagTopic, bytes)
            Log time, topic and message of each record.
        """
        add, counts = self._mcap.add_message, self.counts
        first, last = self.first_ns, self.last_ns
        for stamp, topic, data in records:
            cid = topic.channel_id
            add(cid, stamp, data, stamp)
            counts[cid] += 1
            if first is None or stamp < first:
                first = stamp
            if last is None or stamp > last:
                last = stamp
        self.first_ns, self.last_ns = first, last

    def flush(self) -> None:
        """Close the chunk in progress and hand everything written to the OS."""
        self._mcap.flush()

    def close(self) -> None:
        """Finish the file (``rosbag2`` metadata record, summary, footer) and write
        ``metadata.yaml``; safe to call twice."""
        if self._mcap is None:
            return
        text = metadata_yaml(self._metadata())
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": text, "ROS_DISTRO": "jazzy"})
        self._mcap.finish()
        self._file.close()
        self._mcap = None
        (self.path / "metadata.yaml").write_text(
            metadata_yaml({"rosbag2_bagfile_information": self._metadata()}))

    def _metadata(self) -> dict[str, Any]:
        counts = [TopicCount(t.name, t.msgtype, message_type(t.msgtype).rihs01, t.qos_profiles,
                             self.counts[t.channel_id]) for t in self.topics]
        return bag_metadata(self.file_name, counts, self.first_ns or 0, self.last_ns or 0,
                            to_custom_data(self.run_info))


def write_trajectory(
    path: Path, trajectory: Mapping[str, np.ndarray], ts: float, metadata: Mapping[str, Any]
) -> Path:
    """Write an in-process simulation in the format of a recorded lock-step run.

    Each key except ``"t"`` becomes the Float64 topic ``/<key>``; ``/clock`` carries the
    step time. Message k is stamped ``k * ts`` (ns), or ``(k + 1) * ts`` on the topics of
    :data:`~hysteresis_control.topics.AFTER_THE_STEP`, as a recorded lock-step run
    stamps them. Step by step the order is ``/clock`` then the topics in the mapping's
    order.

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
    signals = {name: np.asarray(values, dtype=np.float64)
               for name, values in trajectory.items() if name != "t"}
    lengths = {len(values) for values in signals.values()}
    if len(lengths) > 1:
        raise ValueError(f"trajectory arrays differ in length: "
                         f"{ {k: len(v) for k, v in signals.items()} }")
    steps = lengths.pop() if lengths else 0
    # Integer ns from the step index, not from t: k*ts in float would drift off the grid.
    ts_ns = round(ts * 1e9)
    stamps = (np.arange(steps + 1, dtype=np.int64) * ts_ns).tolist()
    with BagWriter(path, metadata, ts) as bag:
        clock = bag.add_topic(CLOCK_TOPIC, CLOCK)
        topics = [(bag.add_topic("/" + name.lstrip("/")), encode_float64(values),
                   stamps[1:] if name.lstrip("/") in AFTER_THE_STEP else stamps)
                  for name, values in signals.items()]
        bag.write_many(record for k, stamp in enumerate(stamps[:steps])
                       for record in ((stamp, clock, encode_clock(stamp)),
                                      *((at[k], topic, messages[k])
                                        for topic, messages, at in topics)))
    return Path(path)
