"""Which processes make up a run of the loop, and which parameters each one gets.

One description, plain data with no ROS import, that both ways of starting the loop turn
into processes: ``hysteresis-control bringup`` (subprocesses, no ``launch`` needed) and
``launch/loop.launch.py`` (``ros2 launch`` on a full ROS 2 install). Keeping it in one
place is what keeps the two from drifting apart: every parameter named here is declared
by the node that receives it (``test/test_launch.py`` checks it against the tables of
:mod:`hysteresis_control.params`).

Start order matters. The recorder comes first, so its readers exist before any loop
writer appears; then the consumers (controller, compensator) before the plant, which owns
time and takes step 0 only once its peers are on the graph (docs/design.md, "Timing
modes").
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["LaunchedNode", "loop_description", "ros_arguments", "LOOP_EXECUTABLES",
           "ROS_BUILTIN_PARAMETERS"]

#: The loop's executables as separate processes, in start order.
LOOP_EXECUTABLES = ("drnn_compensator", "gnnc_controller", "actuator_plant")
#: Parameters every rclpy node declares itself (not in the package's tables).
ROS_BUILTIN_PARAMETERS = frozenset({"use_sim_time"})


@dataclass(frozen=True)
class LaunchedNode:
    """One process of a run.

    Attributes
    ----------
    executable
        Entry point of the package (``ros2 run hysteresis_control <executable>``).
    parameters
        Parameters set on top of the parameter files, in this order.
    uses_config
        The run's parameter YAML applies to it (the loop nodes; not the recorder).
    owns_time
        The run ends when this process ends (the plant, or the composed process).
    nodes
        The node tables its parameters belong to: the executable's own, or the three loop
        nodes for ``composed_loop`` (a ``-p`` applies to every node of a process).
    """

    executable: str
    parameters: Mapping[str, Any] = field(default_factory=dict)
    uses_config: bool = True
    owns_time: bool = False
    nodes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.nodes:
            object.__setattr__(self, "nodes", (self.executable,))


def loop_description(*, mode: str = "lockstep", duration: float = 20.0, record: bool = True,
                     composed: bool = False, realtime_priority: int | None = None,
                     bag_dir: str = "bags", run_name: str | None = None) -> list[LaunchedNode]:
    """The processes of one run, in start order.

    Parameters
    ----------
    mode
        ``lockstep`` (the plant waits for each command) or ``realtime`` (1 kHz wall clock).
    duration
        Simulated seconds the plant runs; 0 runs until shut down.
    record
        Start a ``bag_recorder`` first; the loop nodes then wait for it to match their
        outputs (``observers`` = 1) so the bag misses no step.
    composed
        The three loop nodes in one ``composed_loop`` process.
    realtime_priority
        SCHED_FIFO priority of the loop processes; None leaves the parameter files' value.
    bag_dir, run_name
        Where the recorder writes (``run_name`` None: the recorder picks a dated name).
    """
    loop = {"mode": mode, "observers": 1 if record else 0}
    if realtime_priority is not None:
        loop["realtime_priority"] = int(realtime_priority)
    plant = {**loop, "duration": float(duration)}
    out = []
    if record:
        recorder = {"output_dir": str(bag_dir),
                    # lock-step: stamp with the plant's /clock, so message k is at k·ts, as
                    # in a simulated bag; real time: stamp with the wall clock
                    "use_sim_time": mode == "lockstep"}
        if run_name:
            recorder["run_name"] = run_name
        out.append(LaunchedNode("bag_recorder", recorder, uses_config=False))
    if composed:
        out.append(LaunchedNode("composed_loop", plant, owns_time=True, nodes=LOOP_EXECUTABLES))
    else:
        out += [LaunchedNode(exe, plant if exe == "actuator_plant" else loop,
                             owns_time=exe == "actuator_plant") for exe in LOOP_EXECUTABLES]
    return out


def ros_arguments(node: LaunchedNode, params_files: list[str] = (),
                  extra: list[str] = ()) -> list[str]:
    """The ``--ros-args`` of ``node`` (without that flag): files, then ``-p name:=value``."""
    args = []
    for path in params_files:
        args += ["--params-file", str(path)]
    for name, value in node.parameters.items():
        args += ["-p", f"{name}:={_ros_value(value)}"]
    return [*args, *extra]


def _ros_value(value: Any) -> str:
    """A value as rcl parses it after ``:=`` (YAML): booleans in lower case."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)
