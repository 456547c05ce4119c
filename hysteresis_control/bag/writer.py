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
from collections.abc import Mapping
from datetime import datetime
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter

from .cdr import encode_clock, encode_float64
from .errors import BagError
from .msgtypes import CLOCK, CLOCK_TOPIC, FLOAT64, RUN_INFO_TOPIC, STRING, TYPESTORE, message_type
from .qos import LATCHED_QOS, LOOP_QOS
from .runinfo import build_run_info, to_custom_data

DEFAULT_ROOT = Path("bags")


class _FlushingMcapWriter(McapWriter):
    """rosbags' MCAP storage, flushing each finished chunk to the OS."""

    def close_chunk(self) -> None:
        """Write the pending chunk and push it out of Python's buffer."""
        super().close_chunk()
        self.bio.flush()


class _Rosbag2Writer(Writer):
    """rosbags ``Writer`` whose MCAP storage is :class:`_FlushingMcapWriter`."""

    STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS, StoragePlugin.MCAP: _FlushingMcapWriter}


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

    def close(self) -> None:
        """Finish the file; safe to call twice."""
        if self._writer.storage is not None:
            self._writer.close()


def write_trajectory(
    path: Path, trajectory: Mapping[str, np.ndarray], ts: float, metadata: Mapping[str, Any]
) -> Path:
    """Write an in-process simulation in the format of a recorded lock-step run.

    Each key except ``"t"`` becomes the Float64 topic ``/<key>``; ``/clock`` carries the
    step time. Message k of every topic is stamped ``k * ts`` (ns); step by step the
    order is ``/clock`` then the topics in the mapping's order.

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
        topics = [(bag.add_topic("/" + name.lstrip("/")), encode_float64(values)) for name, values in signals.items()]
        for k, stamp in enumerate(stamps):
            bag.write(clock, stamp, encode_clock(stamp))
            for connection, messages in topics:
                bag.write(connection, stamp, messages[k])
    return Path(path)
