"""``bag_player``: republish a bag's topics (pre-serialized CDR) with ``/clock``.

Parameters: :data:`PLAYER_PARAMETERS` (``--help`` and the README print them). The pacing
thread runs at SCHED_FIFO ``realtime_priority`` while it paces a replay, never while it
replays as fast as possible, since a FIFO thread that never sleeps would keep a core from
everything else. Paced at ×1 with a recorder subscribed, lateness p99 was 0.16–0.22 ms with
priority 10 and 0.31–0.42 ms without in 4 runs on the 2-core VM
(``benchmarks/bench_bag.py``): the subscriber's wake-ups no longer delay a due message;
what remains is the burst of messages due in the same ms (there 9: the first publish
~33 µs, as it wakes the subscriber's idle DDS thread, each other ~7 µs).

The CLI's ``play`` is :func:`add_play_arguments` / :func:`run_play`.
"""

from __future__ import annotations

import argparse
import json
import os
import threading
import time
from collections.abc import Callable
from typing import Any

from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hysteresis_control.bag.errors import BagError
from hysteresis_control.bag.playback import PlaybackStats, build_plan, parse_remap, play
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.nodes.base import declare_spec
from hysteresis_control.nodes.dds_profiles import REPLAY_HEARTBEAT_MS, heartbeat_environment
from hysteresis_control.nodes.executor import freeze_startup_heap, set_realtime_priority
from hysteresis_control.nodes.raw_intake import run_node
from hysteresis_control.nodes.shutdown import flush_publishers
from hysteresis_control.nodes.usage import help_requested, help_text
from hysteresis_control.params import ParameterSpec
from hysteresis_control.topics import message_class, qos_of

__all__ = ["BagPlayer", "PLAYER_PARAMETERS", "add_play_arguments", "main", "run_play"]

ACK_TIMEOUT_S = 5.0
"""At the end, wait this long for reliable subscribers to acknowledge everything."""
DEFAULT_PRIORITY = 10
"""SCHED_FIFO priority of the pacing thread by default: as ros2_control's controller manager
takes SCHED_FIFO by default where it may, a paced replay does, for its timing."""
PLAYER_PARAMETERS = (
    ParameterSpec("bag", "", "bag directory or .mcap file (required)"),
    ParameterSpec("rate", 1.0, "speed factor; 0 publishes as fast as possible", "", 0.0, 1000.0),
    ParameterSpec("topics", (), "recorded topics to replay (empty: all)", item=str),
    ParameterSpec("remap", (), "from:=to rules applied to the recorded names", item=str),
    ParameterSpec("loop", False, "replay until interrupted"),
    ParameterSpec("start_offset", 0.0, "skip the first seconds of the bag", "s", 0.0, 1e9),
    ParameterSpec("clock", True, "publish /clock with bag time unless the bag's own /clock is "
                  "replayed"),
    ParameterSpec("wait_for_subscribers", 0.0, "wait up to this long for every topic to have "
                  "`subscribers` subscribers before starting (a volatile topic only delivers to "
                  "subscribers already matched)", "s", 0.0, 3600.0),
    ParameterSpec("subscribers", 1, "how many subscribers each topic waits for: 2 when a recorder "
                  "records the commands a plant receives, or it misses what was sent before DDS "
                  "matched it", "", 1, 1000),
    ParameterSpec("realtime_priority", DEFAULT_PRIORITY, "SCHED_FIFO priority of the publishing "
                  "thread while it paces a replay (needs root or CAP_SYS_NICE; refused: a warning, "
                  "normal scheduling); 0: normal scheduling", "", 0, 99),
)


class BagPlayer(Node):
    """Node that replays one bag; :meth:`run` does the publishing.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).

    Raises
    ------
    BagError
        The bag cannot be read.
    ValueError
        Unknown topic or malformed remap rule.
    """

    NAME = "bag_player"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        values = {spec.name: declare_spec(self, spec) for spec in PLAYER_PARAMETERS}
        path, self.rate, self.loop = values["bag"], values["rate"], values["loop"]
        topics, remap = values["topics"], parse_remap(values["remap"])
        self.wait_s, self.subscribers = values["wait_for_subscribers"], values["subscribers"]
        self.priority = values["realtime_priority"]
        if not path:
            raise ValueError("parameter 'bag' is required")
        self.plan = build_plan(read_bag(path, keep_raw=True), topics, remap, values["start_offset"],
                               values["clock"])
        # The recorded depth (10 000): a keep-last writer drops what a slow subscriber has not
        # acknowledged beyond it (at 100, a lock-step actuator_plant fed at ×5 lost 7 939 of the
        # 18 850 commands, and a recorder 4 % of a replay as fast as possible).
        self._publishers = [
            self.create_publisher(message_class(msgtype), topic, qos_of(msgtype).to_rclpy())
            for topic, msgtype in zip(self.plan.topics, self.plan.msgtypes)
        ]

    def _wait_for_subscribers(self) -> None:
        deadline = time.monotonic() + self.wait_s
        while time.monotonic() < deadline and any(p.get_subscription_count() < self.subscribers
                                                  for p in self._publishers):
            time.sleep(0.02)

    def run(self, stop: Callable[[], bool] = lambda: False) -> PlaybackStats:
        """Wait for subscribers (if asked), replay until done or ``stop()``, then wait for
        acknowledgements.

        Returns
        -------
        PlaybackStats
            Count, wall time and lateness of the replay.
        """
        self._wait_for_subscribers()
        freeze_startup_heap()   # no full-collection pause (tens of ms) inside the paced loop
        if self.priority and self.rate:
            try:
                set_realtime_priority(self.priority, this_thread_only=True)
            except PermissionError as exc:
                self.get_logger().warning(
                    f"SCHED_FIFO {self.priority} not granted ({exc}): replaying at normal "
                    f"scheduling, less punctually; realtime_priority:=0 asks for normal scheduling")
        publishers = [p.publish for p in self._publishers]
        stats = play(
            self.plan,
            lambda index, data: publishers[index](data),
            rate=self.rate or None,
            repeat=None if self.loop else 1,
            stop=stop,
        )
        flush_publishers([self], ACK_TIMEOUT_S)
        return stats


def _replay(args: list[str] | None, overrides: list[Parameter]) -> int:
    """Shared body of :func:`main` and :func:`run_play`: Ctrl-C or SIGTERM ends the replay
    after the message in flight, and what was published still reaches its subscribers."""
    # Deep histories publish without stalls only with a short heartbeat (nodes.dds_profiles).
    os.environ.update(heartbeat_environment(REPLAY_HEARTBEAT_MS))

    def serve(node: BagPlayer, stop: threading.Event) -> int:
        print(json.dumps(node.run(stop.is_set).as_dict()))
        return 0
    return run_node(lambda: BagPlayer(parameter_overrides=overrides), serve, args,
                    (BagError, ValueError, ParameterException))


def main(args: list[str] | None = None) -> int:
    """Console entry point (``ros2 run hysteresis_control bag_player --ros-args -p bag:=…``).

    Parameters
    ----------
    args : list of str, optional
        Command line; default ``sys.argv``.

    Returns
    -------
    int
        0, or 2 for an unusable bag or parameter.
    """
    if help_requested(args):
        print(help_text(__doc__, [BagPlayer.NAME]))
        return 0
    return _replay(args, [])


def add_play_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``play``'s arguments to a (sub)parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Parser to extend.
    """
    parser.add_argument("bag", help="bag directory or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0,
                        help="speed factor; 0 = as fast as possible")
    parser.add_argument("--topics", nargs="+", default=[],
                        help="recorded topics to replay (default all)")
    parser.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO", help="rename topics")
    parser.add_argument("--loop", action="store_true", help="replay until Ctrl-C")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="SECONDS",
                        help="skip the bag's start")
    parser.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    parser.add_argument("--wait", type=float, default=2.0, metavar="SECONDS",
                        help="wait up to this long for subscribers before starting (default 2)")
    parser.add_argument("--subscribers", type=int, default=1, metavar="N",
                        help="subscribers each topic waits for (default 1; e.g. 2 for a plant and "
                             "a recorder)")
    parser.add_argument("--rt-priority", type=int, default=DEFAULT_PRIORITY, metavar="P",
                        help=f"SCHED_FIFO priority of the publishing thread while pacing "
                             f"(default {DEFAULT_PRIORITY}; needs root or CAP_SYS_NICE, else a "
                             f"warning and normal scheduling; 0: normal scheduling)")


def run_play(args: argparse.Namespace) -> int:
    """Run ``play`` with parsed arguments.

    Parameters
    ----------
    args : argparse.Namespace
        From a parser set up by :func:`add_play_arguments`.

    Returns
    -------
    int
        0, or 2 for an unusable bag or option (the reason goes to stderr).
    """
    overrides = [
        Parameter("bag", value=str(args.bag)),
        Parameter("rate", value=float(args.rate)),
        Parameter("loop", value=bool(args.loop)),
        Parameter("start_offset", value=float(args.start_offset)),
        Parameter("clock", value=not args.no_clock),
        Parameter("wait_for_subscribers", value=float(args.wait)),
        Parameter("subscribers", value=int(args.subscribers)),
        Parameter("realtime_priority", value=int(args.rt_priority)),
    ]
    overrides += [Parameter(name, Parameter.Type.STRING_ARRAY, list(values))
                  for name, values in (("topics", args.topics), ("remap", args.remap)) if values]
    return _replay(None, overrides)


if __name__ == "__main__":
    raise SystemExit(main())
