"""What outside readers make of a bag: rosbags' AnyReader and mcap's indexed reader."""

from collections import Counter
from pathlib import Path

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader


def anyreader_counts(bag: Path) -> dict[str, int]:
    """Messages per topic as rosbags' AnyReader iterates them (metadata.yaml + MCAP)."""
    with AnyReader([bag]) as reader:
        return dict(Counter(connection.topic for connection, _, _ in reader.messages()))


def indexed_mcap_counts(bag: Path) -> dict[str, int]:
    """Messages per topic from mcap's indexed reader, which needs the summary and footer."""
    (file,) = sorted(bag.glob("*.mcap"))
    with file.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "no MCAP summary"
        counts = Counter(channel.topic for _, channel, _ in reader.iter_messages())
    by_id = {c.id: c.topic for c in summary.channels.values()}
    assert {by_id[i]: n for i, n in summary.statistics.channel_message_counts.items()} == counts
    return dict(counts)
