"""``hysteresis-control bringup``: start the whole loop as separate processes.

What ``ros2 launch hysteresis_control loop.launch.py`` does on a full ROS 2 install,
without needing ``launch``: start the recorder, then the compensator, controller and
actuator_plant (or the composed process), wait for discovery (the plant starts step 0
only when its peers are on the graph), run for the duration or until Ctrl-C, stop every
process with SIGINT (escalating to SIGTERM/SIGKILL if one hangs), and print a summary.

The loop outlives its recorder: when ``bag_recorder`` dies, a new one records the rest of
the run into a new bag, ``<run>_1`` (then ``_2``, …), a split of the same run, and bringup
says so (``--on-recorder-exit stop`` ends the run instead). What the dead recorder left is
made whole by ``hysteresis-control repair``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from hysteresis_control.launch_description import (
    LOOP_EXECUTABLES,
    LaunchedNode,
    loop_description,
    ros_arguments,
)
from hysteresis_control.params import DEFAULT_CONFIG, config_dir

__all__ = ["add_arguments", "run", "LOOP_EXECUTABLES", "node_command"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, default=config_dir() / DEFAULT_CONFIG,
                        help="parameter YAML file (default: %(default)s)")
    parser.add_argument("--duration", type=float, default=20.0,
                        help="simulated seconds to run; 0 runs until Ctrl-C (default: %(default)s)")
    parser.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: the plant waits for each command; realtime: 1 kHz wall clock",
    )
    parser.add_argument(
        "--composed",
        action="store_true",
        help="run the three nodes in one process on one executor (faster)",
    )
    parser.add_argument(
        "--no-record", dest="record", action="store_false", help="do not start the bag recorder"
    )
    parser.add_argument(
        "--view",
        action="store_true",
        help="also start live_view: watch the loop in Foxglove at ws://127.0.0.1:8765 "
        "(docs/foxglove.md); the loop does not wait for it",
    )
    parser.add_argument(
        "--rt-priority",
        type=int,
        default=None,
        metavar="P",
        help="SCHED_FIFO priority 1-99 of the loop processes (realtime_priority; needs root or "
        "CAP_SYS_NICE). What a recorded composed real-time run needs on a small machine; "
        "three processes sharing two cores do worse with it (docs/benchmarks.md)",
    )
    parser.add_argument(
        "--bag-dir", type=Path, default=Path("bags"), help="folder for recorded bags"
    )
    parser.add_argument(
        "--on-recorder-exit",
        choices=("split", "stop"),
        default="split",
        help="when the recorder dies: split (default) keeps the loop running and "
        "records the rest into <run>_1, <run>_2, ...; stop ends the run",
    )
    parser.add_argument(
        "--run-name", default=None, help="bag name (default: <config>_<mode>_<time>)"
    )
    parser.add_argument(
        "--ros-args",
        dest="extra",
        nargs=argparse.REMAINDER,
        default=[],
        help="extra ROS arguments passed to every loop node (e.g. -p k_d:=120.0)",
    )


def node_command(executable: str, ros_args: list[str]) -> list[str]:
    """The command line that starts one executable with this interpreter, as ``ros2 run`` would."""
    module = {"composed_loop": "composed"}.get(executable, executable)
    return [sys.executable, "-m", f"hysteresis_control.nodes.{module}", "--ros-args", *ros_args]


def run(args: argparse.Namespace) -> int:
    from hysteresis_control.params import ParameterError, node_parameters

    try:
        params = node_parameters(args.config)  # fail fast, in this process, on a bad file
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    run_name = args.run_name or f"{args.config.stem}_{args.mode}_{time.strftime('%Y%m%d_%H%M%S')}"
    # The processes and their parameters: the same description as launch/loop.launch.py.
    nodes = loop_description(
        mode=args.mode,
        duration=args.duration,
        record=args.record,
        composed=args.composed,
        realtime_priority=args.rt_priority,
        bag_dir=str(args.bag_dir),
        run_name=run_name,
    )

    procs: dict[str, subprocess.Popen] = {}
    recording = None
    try:
        # Before the loop, so a viewer already connected sees it from the start. A recorder
        # serves the viewer itself (view:=true, from the samples it takes anyway); without one,
        # live_view takes the loop nodes' view feeds (docs/benchmarks.md, Live view).
        if args.view and not args.record:
            procs["live_view"] = _start("live_view", [], env)
        for node in nodes:
            if node.uses_config:
                procs[node.executable] = _start(
                    node.executable, ros_arguments(node, [str(args.config)], args.extra), env
                )
            else:  # the recorder: the run's description and topics come in a file of their own
                recording = procs[node.executable] = _Recording(node, args, run_name, params, env)
                time.sleep(1.0)  # the recorder's readers exist before any loop writer appears
            if node.owns_time:
                plant = procs[node.executable]
        stats = _supervise(plant, procs, args.duration)
    except (KeyboardInterrupt, _shutdown_exception()):
        stats = None
        print("\ninterrupted: stopping the loop", file=sys.stderr)
    finally:
        codes = _stop_all(procs)
    failed = {name: code for name, code in codes.items() if code not in (0, -signal.SIGINT)}
    _print_summary(
        stats, recording.bags if recording else [], failed, params["actuator_plant"]["ts"]
    )
    return 1 if failed else 0


MAX_SPLITS = 10
"""A recorder that keeps dying (a full disk, say) is replaced this many times; its next exit
ends the run as with ``--on-recorder-exit stop``."""


class _Recording:
    """The run's recorder; when it dies (``--on-recorder-exit split``) a new one records the
    rest of the run into the next bag of the split, ``<run>_1``, ``<run>_2``, …

    It stands for the current recorder process where bringup keeps its processes
    (``poll``, ``send_signal``, ``wait``, ``returncode``).

    Parameters
    ----------
    node : LaunchedNode
        The recorder as the launch description gives it.
    args : argparse.Namespace
        bringup's arguments.
    run_name : str
        Name of the run, and of its first bag.
    params : dict
        The loop nodes' parameters (stored in every bag of the run).
    env : dict of str to str
        Environment of the recorder processes.
    """

    def __init__(
        self,
        node: LaunchedNode,
        args: argparse.Namespace,
        run_name: str,
        params: dict,
        env: dict[str, str],
    ) -> None:
        self.node, self.args, self.run_name, self.params, self.env = (
            node,
            args,
            run_name,
            params,
            env,
        )
        self.bags: list[Path] = []
        self.exits: list[int] = []
        self.process = self._start()

    def _start(self) -> subprocess.Popen:
        part = len(self.bags)
        name = self.run_name if part == 0 else f"{self.run_name}_{part}"
        node = replace(self.node, parameters={**self.node.parameters, "run_name": name})
        self.bags.append(self.args.bag_dir / name)
        params_file = _recorder_params(
            self.args, name, self.params, split={"run": self.run_name, "part": part}
        )
        return _start(node.executable, ros_arguments(node, [str(params_file)]), self.env)

    def poll(self) -> int | None:
        """The current recorder's exit status, None while it runs."""
        return self.process.poll()

    def send_signal(self, signum: int) -> None:
        """Signal the current recorder."""
        self.process.send_signal(signum)

    def wait(self, timeout: float | None = None) -> int:
        """Wait for the current recorder to exit."""
        return self.process.wait(timeout=timeout)

    @property
    def returncode(self) -> int | None:
        """The current recorder's exit status, once it has exited."""
        return self.process.returncode

    def restart_if_dead(self) -> None:
        """Start the next recorder of the split if this one has exited (unless
        ``--on-recorder-exit stop`` or after :data:`MAX_SPLITS`: its exit then ends the run)."""
        code = self.process.poll()
        if code is None or self.args.on_recorder_exit == "stop" or len(self.bags) > MAX_SPLITS:
            return
        self.exits.append(code)
        dead = self.bags[-1]
        self.process = self._start()
        print(
            f"\nwarning: bag_recorder exited (status {code}) while the loop runs: the loop goes "
            f"on, recording continues in {self.bags[-1]} (a split of run {self.run_name}); "
            f"{dead} is kept as it is (repair a killed one with: hysteresis-control repair "
            f"{dead})",
            file=sys.stderr,
        )


def _recorder_params(
    args: argparse.Namespace, run_name: str, params: dict, split: dict[str, Any]
) -> Path:
    """A parameter file carrying the run's description into the bag (JSON in a YAML string)."""
    import tempfile

    from hysteresis_control import __version__

    info = {
        "mode": args.mode,
        "split": split,
        "ts": params["actuator_plant"]["ts"],
        "config_file": str(args.config),
        "package_version": __version__,
        "duration_s": args.duration,
        "composed": args.composed,
        "extra_ros_args": args.extra,
        "parameters": {
            node: {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}
            for node, values in params.items()
        },
    }
    from hysteresis_control.nodes.bag_recorder import DEFAULT_TOPICS
    from hysteresis_control.topics import APPLIED_TOPIC, CLOCK_TOPIC

    # Only what the mode publishes: /clock exists in lock-step, u_applied in real time.
    absent = APPLIED_TOPIC if args.mode == "lockstep" else CLOCK_TOPIC
    topics = [t for t in DEFAULT_TOPICS if t != absent]
    path = Path(tempfile.mkdtemp(prefix="hysteresis_bringup_")) / f"{run_name}_recorder.yaml"
    # JSON is YAML with every string quoted: rcl reads a bare y as a boolean.
    path.write_text(
        json.dumps(
            {
                "bag_recorder": {
                    "ros__parameters": {
                        "metadata_json": json.dumps(info),
                        "topics": topics,
                        "view": bool(args.view),
                    }
                }
            }
        )
    )
    return path


def _shutdown_exception() -> type[BaseException]:
    """rclpy's signal handler turns Ctrl-C/SIGTERM inside spin into this exception."""
    from rclpy.executors import ExternalShutdownException

    return ExternalShutdownException


def _start(executable: str, ros_args: list[str], env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(node_command(executable, ros_args), env=env, start_new_session=True)


def _supervise(
    plant: subprocess.Popen, procs: dict[str, subprocess.Popen], duration: float
) -> dict | None:
    """Wait for the plant to finish (or a node to die), showing progress from ``loop_stats``;
    a dead recorder is replaced (see :class:`_Recording`)."""
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import String

    from hysteresis_control.topics import LATCHED_QOS

    rclpy.init(args=[])
    node = Node("bringup_supervisor")
    latest: dict[str, Any] = {}

    def on_stats(msg: String) -> None:
        latest.clear()
        latest.update(json.loads(msg.data))
        if duration > 0 and latest.get("planned_steps"):
            frac = latest["steps"] / latest["planned_steps"]
            bar = "#" * int(30 * frac)
            print(
                f"\r[{bar:<30}] {100 * frac:5.1f} %  step {latest['steps']}  "
                f"wall {latest.get('wall_time_s', 0):.1f} s",
                end="",
                file=sys.stderr,
                flush=True,
            )

    node.create_subscription(String, "loop_stats", on_stats, LATCHED_QOS.to_rclpy())
    try:
        while plant.poll() is None:
            rclpy.spin_once(node, timeout_sec=0.2)
            for recording in (p for p in procs.values() if isinstance(p, _Recording)):
                recording.restart_if_dead()
            dead = [n for n, p in procs.items() if p is not plant and p.poll() is not None]
            if dead:
                print(
                    f"\nerror: {', '.join(dead)} exited early (status "
                    f"{', '.join(str(procs[n].returncode) for n in dead)})",
                    file=sys.stderr,
                )
                break
        deadline = time.monotonic() + 1.0
        while not latest.get("final") and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(file=sys.stderr)
    return dict(latest) or None


def _stop_all(procs: dict[str, subprocess.Popen]) -> dict[str, int]:
    """SIGINT the loop first and the recorder last, so it records the final samples."""
    order = [n for n in procs if n != "bag_recorder"] + [n for n in procs if n == "bag_recorder"]
    for name in order:
        proc = procs[name]
        for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if proc.poll() is not None:
                break
            proc.send_signal(sig)
            try:
                proc.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                print(f"warning: {name} ignored {sig.name}", file=sys.stderr)
    return {name: proc.returncode for name, proc in procs.items()}


def _print_summary(stats: dict | None, bags: list[Path], failed: dict[str, int], ts: float) -> None:
    print("== loop summary ==")
    if stats:
        simulated = stats["steps"] * ts
        rt = simulated / stats["wall_time_s"] if stats.get("wall_time_s") else float("nan")
        print(
            f"steps: {stats['steps']}  mode: {stats['mode']}  "
            f"wall time: {stats['wall_time_s']:.2f} s  ({rt:.2f}x real time)"
        )
        for key in (
            "round_trip_p50_us",
            "round_trip_p99_us",
            "jitter_p99_us",
            "stale_fraction",
            "rejected_commands",
        ):
            if key in stats:
                print(f"{key}: {stats[key]:.4g}")
    from hysteresis_control.bag.errors import BagError
    from hysteresis_control.bag.inspect import format_report, inspect_bag

    for bag_path in (bag for bag in bags if bag.exists()):
        try:
            print(format_report(inspect_bag(bag_path)))
        except BagError as exc:
            print(f"error: {exc}")
        print(f"bag: {bag_path}")
    if len(bags) > 1:
        print(
            f"the recorder died {len(bags) - 1} time(s): the run is split into "
            f"{', '.join(str(bag) for bag in bags)}"
        )
    for name, code in failed.items():
        print(f"error: {name} exited with status {code}")
