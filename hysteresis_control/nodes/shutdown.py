"""Stopping a node process without losing its last samples.

rclpy's own SIGINT/SIGTERM handlers shut the context down at once, and every DDS writer
of the process goes with it: samples that a slower reader (the recorder) had not yet
acknowledged are lost. On a loaded CI machine that was the last 5 ``u`` of a 30-s
lock-step run. Here a signal only asks the spin loop to stop after the callback it is
in, so no step is left half done; the process then publishes its final reports, waits
(bounded) until every subscriber has acknowledged every sample, and shuts down. A
second signal interrupts at once, as rclpy's would.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from rclpy.duration import Duration
from rclpy.node import Node

__all__ = ["FLUSH_TIMEOUT_S", "flush_publishers", "stop_on_signals"]

FLUSH_TIMEOUT_S = 2.0
"""Longest a stopping process waits for its subscribers' acknowledgements, all topics together."""


@contextmanager
def stop_on_signals() -> Iterator[threading.Event]:
    """Turn SIGINT and SIGTERM into a stop request for the duration of the block.

    Yields
    ------
    threading.Event
        Set by the first signal; spin loops test it between callbacks. A second
        signal raises :class:`KeyboardInterrupt`. Outside the main thread (where
        Python cannot install handlers) the event is only set by its owner.
    """
    stop = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def request(signum: int, frame: object) -> None:
        if stop.is_set():
            raise KeyboardInterrupt
        stop.set()

    previous = {s: signal.signal(s, request) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def flush_publishers(nodes: Sequence[Node], timeout_s: float = FLUSH_TIMEOUT_S) -> list[str]:
    """Wait until every matched subscriber has acknowledged every sample the nodes published.

    Parameters
    ----------
    nodes : sequence of rclpy.node.Node
        Nodes whose publishers to flush; their context must still be valid.
    timeout_s : float
        Deadline for all publishers together.

    Returns
    -------
    list of str
        Topics with samples still unacknowledged at the deadline (empty when all arrived).
    """
    deadline = time.monotonic() + timeout_s
    pending = []
    for node in nodes:
        for publisher in node.publishers:
            left = max(0.0, deadline - time.monotonic())
            if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                pending.append(publisher.topic_name)
    return pending
