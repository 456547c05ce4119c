"""``live_view``: serve the loop's topics to Foxglove over its WebSocket protocol, live.

Open Foxglove, connect to ``ws://127.0.0.1:8765`` (Open connection → Foxglove WebSocket)
and import ``config/foxglove/loop_layout.json`` (docs/foxglove.md describes its panels).

Every topic is a channel with its ROS 2 schema, its samples the CDR bytes DDS delivered.
With ``source: feed`` (the default) a loop topic's samples come from its view feed, which the
loop node publishing it decimates to its ``view_rate``
(:mod:`hysteresis_control.nodes.view_feed`): the viewer is handed ``view_rate`` samples a
second of each (100 by default), not 1 000, which keeps a viewer in a process of its own from
slowing the loop. With ``source: raw`` it takes every sample of the topics themselves and
decimates them to ``rate`` (:mod:`hysteresis_control.view.decimation`), for topics no loop
node publishes (a replayed bag). The loop never waits for the viewer: best-effort
subscriptions (no writer keeps anything for them), taken in batches as the recorder takes
its own (:class:`~hysteresis_control.nodes.raw_intake.BatchedNode`), every thread under
SCHED_IDLE: the viewer runs only on CPU time the loop leaves, and on a machine with none to
spare it loses samples, never the loop.
The server binds to ``host`` (127.0.0.1 by default: this machine only) and says where at
start.

Parameters: :data:`~hysteresis_control.params.LIVE_VIEW_PARAMETERS`.
"""

from __future__ import annotations

from typing import Any

import foxglove
from rclpy.exceptions import ParameterException
from rclpy.qos import QoSProfile, qos_profile_sensor_data

from hysteresis_control.nodes.base import declare_spec
from hysteresis_control.nodes.raw_intake import BatchedNode, run_batched
from hysteresis_control.params import LIVE_VIEW_PARAMETERS
from hysteresis_control.topics import LOOP_TOPICS, topic_type, view_feed_topic
from hysteresis_control.view.decimation import Decimator
from hysteresis_control.view.schemas import MESSAGE_ENCODING, channel_schema

__all__ = ["VIEWER_QOS", "LiveView", "main"]

VIEWER_QOS = QoSProfile(history=qos_profile_sensor_data.history, depth=200,
                        reliability=qos_profile_sensor_data.reliability)
"""Best effort, volatile, keep-last 200 (0.2 s of a 1 kHz topic): no writer waits for the
viewer, and a viewer descheduled for ten polls loses nothing."""


class LiveView(BatchedNode):
    """Node forwarding its topics, decimated, to a Foxglove WebSocket server.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``).
    """

    NAME = "live_view"
    scheduling = "idle"   # the loop first: a starved viewer loses samples, the loop nothing

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(self.NAME, **kwargs)
        values = {spec.name: declare_spec(self, spec) for spec in LIVE_VIEW_PARAMETERS}
        self.server = foxglove.start_server(name="hysteresis_control", host=values["host"],
                                            port=values["port"])
        self._channels = []   # in the intake's order
        self._fed = []        # whether each one's samples come decimated by a view feed
        feed = values["source"] == "feed"
        for topic in map(self.resolve_topic_name, values["topics"]):
            msgtype = topic_type(topic)
            fed = feed and topic.rsplit("/", 1)[-1] in LOOP_TOPICS
            self.intake.subscribe(view_feed_topic(topic) if fed else topic, msgtype, VIEWER_QOS)
            self._channels.append(foxglove.Channel(topic, message_encoding=MESSAGE_ENCODING,
                                                   schema=channel_schema(msgtype)))
            self._fed.append(fed)
        self._decimator = Decimator(values["rate"], len(self._channels))
        where = "this machine only" if values["host"].startswith("127.") else "other machines too"
        rate = "at the loop nodes' view_rate" if feed else f"at {values['rate']:g} Hz"
        self.get_logger().info(f"Foxglove WebSocket server on ws://{values['host']}:"
                               f"{self.server.port} ({where}), {len(self._channels)} topics "
                               f"{rate} (source {values['source']})")

    def poll(self) -> int:
        """Take every sample that arrived and send those the decimation keeps.

        Returns
        -------
        int
            Samples sent.
        """
        sent, keep = 0, self._decimator.keep
        for index, (channel, fed, samples) in enumerate(
                zip(self._channels, self._fed, self.intake.take())):
            for data, info in samples:
                stamp = info["received_timestamp"]
                if fed or keep(index, stamp):
                    channel.log(data, log_time=stamp)
                    sent += 1
        return sent

    def close(self) -> None:
        """Stop the server (its clients see the connection close); idempotent."""
        super().close()
        self.server.stop()


def main(args: list[str] | None = None) -> int:
    """Console entry point: serve until SIGINT/SIGTERM; exit status 2 when a parameter is
    invalid or the port cannot be bound (:func:`run_batched`)."""
    return run_batched(LiveView, args, (ValueError, ParameterException, RuntimeError), __doc__)


if __name__ == "__main__":
    raise SystemExit(main())
