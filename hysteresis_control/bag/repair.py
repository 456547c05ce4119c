"""Make a damaged bag whole again, as ``ros2 bag reindex`` and ``mcap recover`` do.

A recorder killed with SIGKILL leaves an MCAP file without summary or footer and no
``metadata.yaml``: only a reader that walks the file from the start (ours, mcap's stream
reader) opens it. :func:`repair_bag` reads every message that is complete on disk
(:func:`~hysteresis_control.bag.reader.read_bag`) and writes them, in log-time order and with
their stamps, topics, QoS profiles and run description, into a new bag through
:class:`~hysteresis_control.bag.writer.BagWriter`: MCAP with summary and footer and a
``metadata.yaml`` with the recovered counts, which rosbags, rosbag2 and the indexed mcap
readers (Foxglove's among them) open. The damaged bag stays as it was unless asked.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

from ..topics import RUN_INFO_TOPIC
from .errors import BagError
from .reader import BagContents, read_bag
from .writer import BagWriter

BACKUP_SUFFIX = ".bak"
"""``--in-place`` keeps the damaged bag beside the repaired one under this suffix."""
REPAIRED_SUFFIX = "_repaired"
"""Default name of the repaired bag: the damaged one's with this suffix."""


@dataclass(frozen=True)
class RepairResult:
    """What :func:`repair_bag` did.

    Attributes
    ----------
    source : Path
        The damaged bag as read (the backup after ``in_place``).
    output : Path
        The repaired bag.
    counts : dict of str to int
        Messages per topic in the repaired bag.
    problems : tuple of str
        What was wrong with the damaged bag.
    """

    source: Path
    output: Path
    counts: dict[str, int]
    problems: tuple[str, ...]


def repair_command(path: Path) -> str:
    """The command line that repairs the bag at ``path`` (for damage reports)."""
    return f"hysteresis-control repair {path}"


def default_output(path: Path) -> Path:
    """Where :func:`repair_bag` writes unless told: ``<bag>_repaired`` beside the bag."""
    path = Path(path)
    return path.with_name(path.name.removesuffix(".mcap") + REPAIRED_SUFFIX)


def _write_repaired(bag: BagContents, output: Path) -> dict[str, int]:
    """Write every recovered message of ``bag`` into a new bag at ``output``, in the order
    :func:`~hysteresis_control.bag.reader.read_bag` numbers them (log time, then file)."""
    run_info = bag.topics.get(RUN_INFO_TOPIC)
    start_ns = int(run_info.log_time_ns[0]) if run_info is not None and run_info.count else 0
    copied = [topic for name, topic in bag.topics.items() if name != RUN_INFO_TOPIC]
    with BagWriter(output, bag.run_info, start_ns=start_ns) as writer:
        handles = [writer.add_topic(topic.name, topic.msgtype, topic.offered_qos)
                   for topic in copied]
        # (position, stamp, topic, CDR): sorted, the bag's order across topics again.
        records = sorted((position, stamp, handle, data)
                         for topic, handle in zip(copied, handles)
                         for position, stamp, data in zip(topic.sequence.tolist(),
                                                          topic.log_time_ns.tolist(), topic.raw))
        writer.write_many((stamp, handle, data) for _, stamp, handle, data in records)
    return {name: topic.count for name, topic in bag.topics.items()}


def repair_bag(path: str | Path, output: str | Path | None = None,
               in_place: bool = False) -> RepairResult:
    """Write a complete bag from a damaged one.

    Parameters
    ----------
    path : str or Path
        The damaged bag (directory or ``.mcap`` file).
    output : str or Path, optional
        Bag directory to create; default ``<bag>_repaired`` beside it. Not with ``in_place``.
    in_place : bool
        Replace the bag by the repaired one, keeping the damaged one as ``<bag>.bak``.

    Returns
    -------
    RepairResult
        Where the repaired bag is and what it holds.

    Raises
    ------
    BagError
        Not a bag, nothing recoverable, not damaged, or an output or backup that exists.
    """
    source = Path(path)
    bag = read_bag(source, keep_raw=True)
    if bag.damage is None:
        raise BagError(source, "is not damaged: nothing to repair")
    if in_place:
        if output is not None:
            raise ValueError("give an output or in_place, not both")
        if source.is_file():
            raise BagError(source, "--in-place repairs a bag directory, not a lone .mcap file")
        backup = source.with_name(source.name + BACKUP_SUFFIX)
        if backup.exists():
            raise BagError(backup, "exists already: move it away to repair in place")
        source.rename(backup)
        try:
            counts = _write_repaired(bag, source)
        except BaseException:   # the damaged bag goes back where it was
            shutil.rmtree(source, ignore_errors=True)
            backup.rename(source)
            raise
        return RepairResult(backup, source, counts, bag.damage.problems)
    target = Path(output) if output is not None else default_output(bag.path)
    return RepairResult(bag.path, target, _write_repaired(bag, target), bag.damage.problems)
