"""Stopping a node process without losing its last samples.

rclpy's own SIGINT/SIGTERM handlers shut the context down at once, and every DDS writer
of the process goes with it: samples that a slower reader (the recorder) had not yet
acknowledged are lost. On a loaded CI machine that was the last 5 ``u`` of a 30-s
lock-step run. Here a signal only asks the spin loop to stop after the callback it is
in, so no step is left half done; the process then publishes its final reports, waits
(bounded) until every subscriber has acknowledged every sample, and shuts down. A
second signal interrupts at once, as rclpy's would.

Closing is bounded as well: a DDS entity whose destruction blocks (Fast DDS and Cyclone DDS
have both had such hangs; one stopped node here hung so on a CI run) would otherwise
keep a stopped process alive until it is killed. :func:`close_deadline` ends it instead, with
the threads' stacks on stderr to show where it hung.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

from rclpy.duration import Duration
from rclpy.node import Node

__all__ = ["CLOSE_TIMEOUT_S", "FLUSH_TIMEOUT_S", "close_deadline", "flush_publishers",
           "stop_on_signals"]

FLUSH_TIMEOUT_S = 2.0
"""Longest a stopping process waits for its subscribers' acknowledgements, all topics together."""
CLOSE_TIMEOUT_S = FLUSH_TIMEOUT_S + 4.0
"""Longest the whole close may take: final reports, the flush, destroying the DDS entities."""
BACKSTOP_S = 2.0
"""Past the deadline, the C-level watchdog's grace: for a hang that holds the GIL."""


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


@contextmanager
def close_deadline(status: Callable[[], int], timeout_s: float = CLOSE_TIMEOUT_S) -> Iterator[None]:
    """End the process if the block (a node's close) does not finish within ``timeout_s``.

    A timer thread then prints the threads' stacks and the reason on stderr and exits with
    ``status()`` (``os._exit``: the stuck call never returns). A hang that holds the GIL
    stops that thread too; :func:`faulthandler.dump_traceback_later` is the backstop
    ``BACKSTOP_S`` later (exit status 1). Both are disarmed when the block ends.

    Parameters
    ----------
    status : callable
        The exit status the process would have had (read when the deadline passes).
    timeout_s : float
        The deadline, from entering the block.
    """
    def expire() -> None:
        print(f"error: closing did not finish within {timeout_s:g} s; exiting without it "
              "(the stacks below show where it hung)", file=sys.stderr, flush=True)
        faulthandler.dump_traceback(file=sys.stderr, all_threads=True)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status())

    timer = threading.Timer(timeout_s, expire)
    timer.daemon = True
    timer.start()
    faulthandler.dump_traceback_later(timeout_s + BACKSTOP_S, exit=True)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
        timer.cancel()
