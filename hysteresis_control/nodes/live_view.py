"""``live_view``: serve the loop's topics to Foxglove over its WebSocket protocol, live.

Open Foxglove, connect to ``ws://127.0.0.1:8765`` (Open connection → Foxglove WebSocket)
and import ``config/foxglove/loop_layout.json`` (docs/foxglove.md describes its panels).

Every topic becomes a channel with its ROS 2 schema; samples go out as the CDR bytes DDS
delivered. The loop never waits for the viewer: the subscriptions are best effort with a
depth of one (a reliable writer keeps nothing for them and expects no acknowledgement),
and ``rate`` times a second the node takes the newest sample of each topic and forwards
it; the samples in between are dropped. All topics are taken at the same instants, so the
k-th forwarded ``u`` and ``v`` belong together, as the layout's XY plots pair them. Every
thread runs under SCHED_BATCH, as the recorder's do. The server binds to ``host``
(127.0.0.1 by default: this machine only) and says where at start.

Parameters: :data:`~hysteresis_control.params.LIVE_VIEW_PARAMETERS`.
"""

from __future__ import annotations

import importlib
import sys
import time
from typing import Any

import foxglove
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions

from hysteresis_control.nodes.base import declare_spec
from hysteresis_control.nodes.executor import freeze_startup_heap, set_batch_scheduling
from hysteresis_control.nodes.shutdown import stop_on_signals
from hysteresis_control.nodes.usage import help_requested, help_text
from hysteresis_control.params import LIVE_VIEW_PARAMETERS
from hysteresis_control.view.schemas import MESSAGE_ENCODING, channel_schema, viewer_type

__all__ = ["LiveView", "main"]

VIEWER_QOS = QoSProfile(history=qos_profile_sensor_data.history, depth=1,
                        reliability=qos_profile_sensor_data.reliability)
"""Best effort, volatile, keep-last 1: only the newest sample waits, and no writer waits."""


class LiveView(Node):
    """Node forwarding the newest sample of each topic to a Foxglove WebSocket server.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).
    """

    NAME = "live_view"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        values = {spec.name: declare_spec(self, spec) for spec in LIVE_VIEW_PARAMETERS}
        self.period_s = 1.0 / values["rate"]
        self.server = foxglove.start_server(name="hysteresis_control", host=values["host"],
                                            port=values["port"])
        self._forward = []
        for topic in map(self.resolve_topic_name, values["topics"]):
            msgtype = viewer_type(topic)
            channel = foxglove.Channel(topic, message_encoding=MESSAGE_ENCODING,
                                       schema=channel_schema(msgtype))
            # Never spun: forward() takes the messages itself.
            package, _, name = msgtype.split("/")
            message = getattr(importlib.import_module(f"{package}.msg"), name)
            subscription = self.create_subscription(message, topic, print, VIEWER_QOS, raw=True)
            self._forward.append((subscription.handle, subscription.msg_type, channel))
        where = "this machine only" if values["host"].startswith("127.") else "other machines too"
        self.get_logger().info(f"Foxglove WebSocket server on ws://{values['host']}:{self.server.port} "
                               f"({where}), {len(self._forward)} topics at {values['rate']:g} Hz")

    def forward(self) -> int:
        """Send each topic's newest sample, if one came since the last call.

        Returns
        -------
        int
            Samples sent.
        """
        sent = 0
        for handle, msgtype, channel in self._forward:
            with handle:
                newest = handle.take_message(msgtype, True)
            if newest is not None:
                channel.log(newest[0], log_time=newest[1]["received_timestamp"])
                sent += 1
        return sent

    def close(self) -> None:
        """Stop the server (its clients see the connection close)."""
        self.server.stop()


def main(args: list[str] | None = None) -> int:
    """Console entry point: serve until SIGINT/SIGTERM.

    Parameters
    ----------
    args : list of str, optional
        Command line (``--ros-args …``); default ``sys.argv``.

    Returns
    -------
    int
        0 on a clean stop, 2 when a parameter is invalid or the port cannot be bound.
    """
    if help_requested(args):
        print(help_text(__doc__, [LiveView.NAME]))
        return 0
    with stop_on_signals() as stop:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = None
        try:
            node = LiveView()
            set_batch_scheduling()
            freeze_startup_heap()
            due = time.monotonic()
            while not stop.is_set():
                due = max(due + node.period_s, time.monotonic())   # behind: no burst to catch up
                stop.wait(due - time.monotonic())
                node.forward()
            return 0
        except (ValueError, ParameterException, RuntimeError) as exc:
            print(f"live_view: error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:   # a second signal
            return 0
        finally:
            if node is not None:
                node.close()
                node.destroy_node()
            rclpy.try_shutdown()


if __name__ == "__main__":
    raise SystemExit(main())
