"""What readers other than ours make of a bag: rosbags' AnyReader and mcap's indexed reader.

Both open a bag only when it is complete (rosbags needs ``metadata.yaml``; mcap's indexed
reader, like Foxglove's, needs the summary and footer), so they are the check that a
repaired or recorded bag is usable outside this package.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from .errors import BagError


def anyreader_counts(bag: Path) -> dict[str, int]:
    """Messages per topic as rosbags' ``AnyReader`` iterates them.

    Parameters
    ----------
    bag : Path
        Bag directory.

    Returns
    -------
    dict of str to int
        Topic name to message count.
    """
    with AnyReader([Path(bag)]) as reader:
        return dict(Counter(connection.topic for connection, _, _ in reader.messages()))


def indexed_mcap_counts(bag: Path) -> dict[str, int]:
    """Messages per topic from mcap's indexed reader (``make_reader(...).iter_messages()``).

    Parameters
    ----------
    bag : Path
        Bag directory holding one ``.mcap`` file.

    Returns
    -------
    dict of str to int
        Topic name to message count, checked against the summary's statistics.

    Raises
    ------
    BagError
        No summary, or statistics that disagree with the messages.
    """
    (file,) = sorted(Path(bag).glob("*.mcap"))
    with file.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is None or not summary.chunk_indexes or summary.statistics is None:
            raise BagError(file, "no MCAP summary (chunk indexes and statistics)")
        counts = Counter(channel.topic for _, channel, _ in reader.iter_messages())
    topics = {channel.id: channel.topic for channel in summary.channels.values()}
    listed = {topics[i]: n for i, n in summary.statistics.channel_message_counts.items()}
    if listed != counts:
        raise BagError(file, f"summary statistics {listed} disagree with the messages "
                             f"{dict(counts)}")
    return dict(counts)
