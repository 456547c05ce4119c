"""``live_view``: serve the loop's topics to Foxglove over its WebSocket protocol, live.

Open Foxglove, connect to ``ws://127.0.0.1:8765`` (Open connection → Foxglove WebSocket)
and import ``config/foxglove/loop_layout.json`` (docs/foxglove.md describes its panels).

Every topic is a channel with its ROS 2 schema, its samples the CDR bytes DDS delivered,
decimated to ``rate`` (:mod:`hysteresis_control.view.decimation`). The loop never waits
for the viewer: best-effort subscriptions (no writer keeps anything for them), taken every
:data:`POLL_PERIOD_S` as the recorder takes its own, every thread under SCHED_BATCH. The
server binds to ``host`` (127.0.0.1 by default: this machine only) and says where at start.

Parameters: :data:`~hysteresis_control.params.LIVE_VIEW_PARAMETERS`.
"""

from __future__ import annotations

import importlib
import sys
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
from hysteresis_control.view.decimation import Decimator
from hysteresis_control.view.schemas import MESSAGE_ENCODING, channel_schema, viewer_type

__all__ = ["LiveView", "POLL_PERIOD_S", "VIEWER_QOS", "main"]

POLL_PERIOD_S = 0.02
"""The node takes its subscriptions' samples this often (a wake-up each, not one a sample)."""
VIEWER_QOS = QoSProfile(history=qos_profile_sensor_data.history, depth=200,
                        reliability=qos_profile_sensor_data.reliability)
"""Best effort, volatile, keep-last 200 (0.2 s of a 1 kHz topic): no writer waits for the
viewer, and a viewer descheduled for ten polls loses nothing."""


class LiveView(Node):
    """Node forwarding its topics, decimated, to a Foxglove WebSocket server.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).
    """

    NAME = "live_view"

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        values = {spec.name: declare_spec(self, spec) for spec in LIVE_VIEW_PARAMETERS}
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
        self._decimator = Decimator(values["rate"], len(self._forward))
        where = "this machine only" if values["host"].startswith("127.") else "other machines too"
        self.get_logger().info(f"Foxglove WebSocket server on ws://{values['host']}:{self.server.port} "
                               f"({where}), {len(self._forward)} topics at {values['rate']:g} Hz")

    def forward(self) -> int:
        """Take every sample that arrived and send those the decimation keeps.

        Returns
        -------
        int
            Samples sent.
        """
        sent, keep = 0, self._decimator.keep
        for index, (handle, msgtype, channel) in enumerate(self._forward):
            with handle:
                while (message := handle.take_message(msgtype, True)) is not None:
                    stamp = message[1]["received_timestamp"]
                    if keep(index, stamp):
                        channel.log(message[0], log_time=stamp)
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
            while not stop.wait(POLL_PERIOD_S):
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
