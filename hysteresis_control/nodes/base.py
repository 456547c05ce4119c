"""What every loop node shares: parameters declared from :mod:`hysteresis_control.params`,
live changes validated all-or-nothing, and the ``main()`` that ``ros2 run`` calls."""

from __future__ import annotations

import math
import os
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64

from hysteresis_control.core.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from hysteresis_control.nodes.dds_profiles import LOOP_HEARTBEAT_MS, heartbeat_environment
from hysteresis_control.nodes.graph_guard import GraphGuard, Watched
from hysteresis_control.nodes.local_bus import LocalBus, LoopPublisher
from hysteresis_control.nodes.shutdown import close_deadline, flush_publishers, stop_on_signals
from hysteresis_control.nodes.usage import help_requested, help_text
from hysteresis_control.nodes.view_feed import FeedingPublisher
from hysteresis_control.params import (
    NODE_PARAMETERS,
    ParameterError,
    ParameterSpec,
    load_parameter_file,
    validate,
)
from hysteresis_control.topics import LOOP_TOPICS, VIEW_FEED_QOS, view_feed_topic

__all__ = ["LoopNode", "run_nodes", "finite", "check_command_line", "declare_spec"]


def finite(x: float, limit: float = 1e12) -> bool:
    """A sample a node may act on: finite and not absurdly large."""
    return math.isfinite(x) and abs(x) <= limit


def _descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    text += f"; allowed: {spec.range_text()}" + ("" if spec.live else "; read-only while running")
    desc = ParameterDescriptor(name=spec.name, description=text, read_only=not spec.live)
    if spec.kind is float and (spec.low is not None or spec.high is not None):
        desc.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if spec.low is None else float(spec.low),
            to_value=math.inf if spec.high is None else float(spec.high), step=0.0)]
    elif spec.kind is int and spec.low is not None and spec.high is not None:
        desc.integer_range = [
            IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=0)
        ]
    if spec.choices:
        desc.additional_constraints = "one of: " + ", ".join(spec.choices)
    return desc


def _ros_value(spec: ParameterSpec):
    if spec.kind is tuple and not spec.default:
        # An empty array is untyped: say which.
        return Parameter.Type.STRING_ARRAY if spec.item is str else Parameter.Type.DOUBLE_ARRAY
    return list(spec.default) if spec.kind is tuple else spec.default


def declare_spec(node: Node, spec: ParameterSpec) -> Any:
    """Declare ``spec`` on ``node`` with its descriptor (description, range, read-only) and
    return the start-up value, checked; :class:`ParameterError` names node, parameter and range."""
    try:
        value = node.declare_parameter(spec.name, _ros_value(spec), _descriptor(spec)).value
    except ParameterException as exc:
        raise ParameterError(
            f"{node.get_name()}: {exc}; parameter '{spec.name}' allows {spec.range_text()}"
        ) from exc
    if value is None:  # an array declared without a value
        value = spec.default
    return spec.check(tuple(value) if spec.kind is tuple else value, node.get_name())


class LoopNode(Node):
    """A node whose parameters come from its table in :data:`NODE_PARAMETERS`.

    Subclasses read ``self.values`` (validated start-up values), may override
    :meth:`check_parameters` for cross-parameter rules, and must implement
    :meth:`apply_parameter` for their live parameters. A node whose table has
    ``allow_multiple_publishers`` (the loop's three) has every input it takes with
    :meth:`create_loop_subscription` watched by a :class:`GraphGuard`, which reports through
    ``self.health`` (created before the first such subscription) and does
    :attr:`WHILE_INTRUDED` while an input has a second publisher.
    """

    #: What the node does while a loop input has a second publisher (for the report).
    WHILE_INTRUDED = "reported only; the loop goes on"

    def __init__(self, node_name: str, bus: LocalBus | None = None, **kwargs: Any) -> None:
        # Before Node.__init__, which may make timers.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        super().__init__(node_name, **kwargs)
        self.bus = bus
        if bus is not None:
            bus.attach(self)
        self.specs = {s.name: s for s in NODE_PARAMETERS[node_name]}
        self.values: dict[str, Any] = {
            spec.name: declare_spec(self, spec) for spec in self.specs.values()
        }
        problem = self.check_parameters(self.values)
        if problem:
            raise ParameterError(f"{self.get_name()}: {problem}")
        self.add_on_set_parameters_callback(self._validate_change)
        self.add_post_set_parameters_callback(self._apply_change)
        self.graph_guard: GraphGuard | None = None
        self._feeds: list[FeedingPublisher] = []

    def create_timer(
        self,
        timer_period_sec: float,
        callback: Callable,
        callback_group: Any = None,
        clock: Clock | None = None,
        autostart: bool = True,
    ):
        """A timer on the steady clock unless ``clock`` says otherwise.

        rclpy's default is ROS time: the system clock without sim time, which NTP may step
        back (every timer then waits until it has caught up), or ``/clock`` with sim time,
        which stands still whenever nobody publishes it. The loop's periods — the real-time
        tick, the watchdog, start-up checks, reports — are wall-clock periods.
        """
        return super().create_timer(
            timer_period_sec, callback, callback_group, clock or self._steady, autostart
        )

    def create_loop_publisher(self, topic: str, qos: Any) -> Any:
        """A Float64 loop topic's publisher: rclpy's, or composed on a bus, a
        :class:`LoopPublisher`; one of :data:`LOOP_TOPICS` with a ``view_rate`` also feeds its
        view feed (:class:`FeedingPublisher`, whether anyone listens there looked up every
        0.1 s)."""
        publisher = self.create_publisher(Float64, topic, qos)
        if self.bus is not None:
            publisher = LoopPublisher(publisher, self.bus, self.resolve_topic_name(topic))
        rate = self.values.get("view_rate", 0.0)
        if topic not in LOOP_TOPICS or not rate:
            return publisher
        feed = self.create_publisher(Float64, view_feed_topic(topic), VIEW_FEED_QOS.to_rclpy())
        publisher = FeedingPublisher(publisher, feed, rate)
        if not self._feeds:
            self.create_timer(0.1, self._refresh_feeds)
        self._feeds.append(publisher)
        publisher.refresh()
        return publisher

    def _refresh_feeds(self) -> None:
        for feed in self._feeds:
            feed.refresh()

    def create_loop_subscription(
        self, topic: str, callback: Callable[[bytes], None], qos: Any
    ) -> None:
        """Take a Float64 loop edge as raw CDR: from DDS, or composed on a bus, from the bus;
        watched by the node's :class:`GraphGuard` if it has one (see the class)."""
        watched = None
        if "allow_multiple_publishers" in self.values:
            if self.graph_guard is None:
                self.graph_guard = GraphGuard(
                    self, self.health, self.values["allow_multiple_publishers"], self.WHILE_INTRUDED
                )
            watched = self.graph_guard.watch(self.resolve_topic_name(topic))
            callback = _noting(self.graph_guard, watched, callback)
        if self.bus is None:
            subscription = self.create_subscription(Float64, topic, callback, qos, raw=True)
            if watched is not None:
                watched.matched = subscription.get_publisher_count
        else:
            self.bus.subscribe(self.resolve_topic_name(topic), self.get_name(), callback)

    def join_when_matched(
        self,
        requirements: Sequence[tuple[Any, int, str | None]],
        join: Callable[[], None],
        period: float = 0.05,
    ) -> None:
        """Call ``join`` once every publisher has its loop peer and enough matched subscriptions.

        Each requirement is (publisher, matched subscriptions, peer node name or None).
        Matching is counted by DDS on the writer's side, so a sample published after ``join``
        reaches every one of them; naming the peer keeps a viewer that subscribed first from
        passing for it. A node joins the loop (subscribes its inputs, or starts time) only
        then, and the readiness of the whole loop follows from its inputs' publishers waiting
        for it in turn.
        """

        def ready(pub: Any, n: int, peer: str | None) -> bool:
            topic = pub.topic_name
            return pub.get_subscription_count() >= n and (
                peer is None
                or (self.bus is not None and peer in self.bus.subscribers(topic))
                or any(i.node_name == peer for i in self.get_subscriptions_info_by_topic(topic))
            )

        def check() -> None:
            if all(ready(*r) for r in requirements):
                timer.cancel()
                self.destroy_timer(timer)
                join()

        timer = self.create_timer(period, check)

    def track_listeners(self, publishers: dict[str, Any], period: float = 0.1) -> dict[str, bool]:
        """``{name: has subscribers}``, refreshed every ``period``: a diagnostic nobody listens
        to is not worth serialising and handing to DDS on every step (a loop edge always is)."""
        listened = {name: True for name in publishers}

        def refresh() -> None:
            for name, pub in publishers.items():
                listened[name] = pub.get_subscription_count() > 0

        refresh()
        self.create_timer(period, refresh)
        return listened

    def on_peer_return(
        self, topic: str, peer: str, callback: Callable[[], None], period: float = 0.2
    ) -> None:
        """Call ``callback`` when node ``peer`` subscribes to ``topic`` again after it went away.

        A restarted node has missed the sample it was waiting for (volatile QoS): its
        upstream re-sends the pending sample, and the loop resumes where it stopped. Only
        the named peer counts, so a recorder or viewer coming and going changes nothing.
        """

        # By endpoint identity, not by name: the subscription of a SIGKILLed peer stays on
        # the graph until its DDS lease expires, so the restarted one overlaps it.
        def endpoints() -> set[tuple[int, ...]]:
            return {
                tuple(i.endpoint_gid)
                for i in self.get_subscriptions_info_by_topic(topic)
                if i.node_name == peer
            }

        state = {"known": endpoints()}

        def check() -> None:
            now = endpoints()
            # A peer's first appearance is the normal start, not a return.
            if now - state["known"] and state["known"]:
                callback()
            state["known"] = now or state["known"]

        self.create_timer(period, check)

    def setup_checkpoint(self, component: Any, kind: str) -> None:
        """Warm-start ``component`` from ``checkpoint.file``; save it periodically and in
        close()."""
        self._learner, self._learner_kind = component, kind
        path = self.values["checkpoint.file"]
        if not path:
            return
        if Path(path).exists():
            try:
                component.load_state_dict(load_checkpoint(path, kind))
                self.get_logger().info(f"warm start from checkpoint {path}")
            except (CheckpointError, ValueError) as exc:
                self.get_logger().error(f"{exc}; starting cold")
        if self.values["checkpoint.period"] > 0:
            self.create_timer(self.values["checkpoint.period"], self.save_checkpoint)

    def save_checkpoint(self) -> None:
        path = self.values.get("checkpoint.file")
        if path and getattr(self, "_learner", None) is not None:
            try:
                save_checkpoint(path, self._learner_kind, self._learner.state_dict())
            except (OSError, ValueError) as exc:  # a full disk must not stop the loop
                self.get_logger().error(
                    f"checkpoint {path} not saved: {exc}", throttle_duration_sec=10.0
                )

    def close(self) -> None:
        """Called once at shutdown, before the node is destroyed."""
        self.save_checkpoint()

    def check_parameters(self, values: dict[str, Any]) -> str | None:
        """Return why a full set of values is inconsistent, or None."""
        return None

    def apply_parameter(self, name: str, value: Any) -> None:  # pragma: no cover - per node
        raise NotImplementedError

    def set_parameters_atomically(self, parameter_list: Sequence[Parameter]) -> SetParametersResult:
        """Check against the table first (the parameter services call this, once per parameter
        for ``set_parameters``): rclpy's descriptor check runs before the callbacks and its
        refusal names neither the node nor the allowed range of a wrong-typed value."""
        result = self._validate_change(parameter_list)
        return super().set_parameters_atomically(parameter_list) if result.successful else result

    def _validate_change(self, params: Sequence[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        for p in params:
            spec = self.specs.get(p.name)
            if spec is None:
                if p.name == "use_sim_time":
                    continue
                return SetParametersResult(successful=False, reason=f"unknown parameter '{p.name}'")
            if not spec.live:
                return SetParametersResult(
                    successful=False,
                    reason=(
                        f"parameter '{p.name}' is read-only while the loop runs (structural); "
                        f"set it in the YAML file and restart the node"
                    ),
                )
            try:
                value = p.value
                candidate[p.name] = spec.check(
                    tuple(value) if spec.kind is tuple else value, self.get_name()
                )
            except ParameterError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        problem = self.check_parameters(candidate)
        if problem:
            return SetParametersResult(successful=False, reason=f"{self.get_name()}: {problem}")
        return SetParametersResult(successful=True)

    def _apply_change(self, params: Sequence[Parameter]) -> None:
        for p in params:
            if p.name in self.specs:
                spec = self.specs[p.name]
                value = spec.check(tuple(p.value) if spec.kind is tuple else p.value)
                self.values[p.name] = value
                self.apply_parameter(p.name, value)


def _noting(
    guard: GraphGuard, watched: Watched, callback: Callable[[bytes], None]
) -> Callable[[bytes], None]:
    """``callback`` that first tells ``guard`` that a sample arrived on ``watched``."""
    heard = guard.heard

    def noted(data: bytes) -> None:
        heard(watched)
        callback(data)

    return noted


def check_command_line(argv: Sequence[str]) -> str:
    """Refuse what rclpy would silently ignore, and return the timing mode asked for.

    Unknown names in ``--params-file`` files and ``-p`` are refused: each file is checked
    section by section against the nodes' tables; a ``-p`` name must belong to at least one
    node, since it applies to every node of the process. The mode is read here because the
    DDS profile depends on it and must be set before ``rclpy.init()``: ``-p mode:=…`` wins
    over the files, as rcl applies them; default lockstep.
    """
    argv = list(argv)
    known = {s.name for specs in NODE_PARAMETERS.values() for s in specs} | {"use_sim_time"}
    from_file = from_option = None
    for i, arg in enumerate(argv[:-1]):
        if arg == "--params-file":
            for node, values in load_parameter_file(argv[i + 1]).items():
                validate(node, values)
                from_file = values.get("mode", from_file)
        elif arg in ("-p", "--param"):
            name, _, value = argv[i + 1].partition(":=")
            if name not in known:
                raise ParameterError(
                    f"-p {argv[i + 1]}: no node has a parameter '{name}' "
                    f"(list them with 'hysteresis-control params')"
                )
            if name == "mode":
                from_option = value
    return from_option or from_file or "lockstep"


def _spin(nodes: Sequence[Node], stop: threading.Event) -> None:
    """Spin with the executor and scheduling the (first) node's parameters ask for."""
    from hysteresis_control.nodes.executor import spin_node

    values = getattr(nodes[0], "values", {})
    kind = values.get("executor", "auto")
    priority = values.get("realtime_priority", 0)
    spin_node(
        nodes, "events" if kind == "auto" else kind, realtime_priority=priority or None, stop=stop
    )


def run_nodes(
    factories: Sequence[Callable[[], Node]],
    args: Sequence[str] | None = None,
    doc: str | None = None,
) -> int:
    """``main()`` body shared by the executables: init, build, spin, clean shutdown.

    A parameter problem at start-up is printed once, naming node, parameter, value and
    range, and the process exits with status 2. SIGINT and SIGTERM stop the spin between
    two callbacks; the nodes then close (final reports, checkpoints) and every sample
    they published is acknowledged by its subscribers before the context goes
    (:mod:`hysteresis_control.nodes.shutdown`). ``--help`` prints ``doc`` (default: the
    first node's module docstring) and the nodes' parameter tables instead
    (:mod:`hysteresis_control.nodes.usage`).
    """
    classes = [
        getattr(factory, "func", factory) for factory in factories
    ]  # a partial in composed mode
    if help_requested(args):
        print(
            help_text(
                doc or sys.modules[classes[0].__module__].__doc__ or "",
                [cls.NAME for cls in classes],
            )
        )
        return 0
    nodes: list[Node] = []
    status = 0
    with stop_on_signals() as stop:
        try:
            # Before rclpy.init: rcl refuses some files (a key without a value) with a bare
            # RCLError traceback that names neither node nor parameter.
            if check_command_line(sys.argv if args is None else args) == "realtime":
                # Writers release acknowledged samples in batches once per heartbeat; at Fast
                # DDS's 3 s a release of ~3000 stalls a tick (nodes.dds_profiles). In lock-step the
                # extra heartbeats cost more than they save (measured, see README).
                os.environ.update(heartbeat_environment(LOOP_HEARTBEAT_MS))
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            for factory, cls in zip(factories, classes):
                try:
                    nodes.append(factory())
                except ValueError as exc:  # the core refuses a combination the table allows
                    if isinstance(exc, ParameterError):
                        raise
                    raise ParameterError(f"{cls.NAME}: {exc}") from exc
            _spin(nodes, stop)
        except ParameterError as exc:
            print(f"error: {exc}", file=sys.stderr)
            status = 2
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            with close_deadline(lambda: status):
                _close(nodes)
    return status


def _close(nodes: Sequence[Node]) -> None:
    """Final reports and checkpoints, then wait for the subscribers' acknowledgements."""
    for node in nodes:
        if isinstance(node, LoopNode):
            node.close()
    if nodes and nodes[0].context.ok():
        pending = flush_publishers(nodes)
        if pending:
            nodes[0].get_logger().warning(
                f"stopping with samples not acknowledged on {', '.join(pending)}"
            )
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()
