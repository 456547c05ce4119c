"""The two ways of starting the loop start the same processes with declared parameters.

``launch/loop.launch.py`` is executed here against stand-ins for ``launch`` and
``launch_ros`` (not installed from PyPI), which record the ``Node`` actions it builds;
``bringup`` runs with its process start replaced by a recorder of command lines. Every
parameter either passes must be in the receiving node's table and within its range.
"""

from __future__ import annotations

import argparse
import importlib.util
import itertools
import sys
import types
from pathlib import Path

import pytest

from hysteresis_control.launch_description import (
    LOOP_EXECUTABLES,
    ROS_BUILTIN_PARAMETERS,
    loop_description,
)
from hysteresis_control.nodes.parameter_tables import parameter_tables
from hysteresis_control.params import node_parameters

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILE = ROOT / "launch" / "loop.launch.py"
CONFIG = ROOT / "config" / "example_7_1.yaml"
CASES = [dict(mode=m, record=r, composed=c)
         for m, r, c in itertools.product(("lockstep", "realtime"), (True, False), (False, True))]
CASE_IDS = [f"{c['mode']}-{'rec' if c['record'] else 'norec'}-"
            f"{'composed' if c['composed'] else '3proc'}" for c in CASES]


def _check_parameters(executable: str, values: dict) -> None:
    """Each value is declared by a node of ``executable`` and its specification accepts it."""
    tables = parameter_tables()
    nodes = LOOP_EXECUTABLES if executable == "composed_loop" else (executable,)
    for name, value in values.items():
        if name in ROS_BUILTIN_PARAMETERS:
            assert isinstance(value, bool), (executable, name, value)
            continue
        specs = [s for node in nodes for s in tables[node] if s.name == name]
        assert specs, f"{executable} is given '{name}', which none of {nodes} declares"
        for spec in specs:
            spec.check(value, executable)


# --- the launch file, against stand-ins for launch / launch_ros ---------------------------

class _Action:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context.launch_configurations[self.name]


def _stand_ins() -> dict[str, types.ModuleType]:
    modules = {name: types.ModuleType(name) for name in (
        "launch", "launch.actions", "launch.event_handlers", "launch.events",
        "launch.substitutions", "launch_ros", "launch_ros.actions")}
    modules["launch"].LaunchDescription = _Action
    for name in ("DeclareLaunchArgument", "EmitEvent", "OpaqueFunction", "RegisterEventHandler"):
        setattr(modules["launch.actions"], name, type(name, (_Action,), {}))
    modules["launch.event_handlers"].OnProcessExit = type("OnProcessExit", (_Action,), {})
    modules["launch.events"].Shutdown = type("Shutdown", (_Action,), {})
    modules["launch.substitutions"].LaunchConfiguration = _LaunchConfiguration
    modules["launch_ros.actions"].Node = type("Node", (_Action,), {})
    return modules


def _launch(monkeypatch, **arguments) -> tuple[list[_Action], list[_Action]]:
    """(Node actions, event handlers) of the launch file for these launch arguments."""
    for name, module in _stand_ins().items():
        monkeypatch.setitem(sys.modules, name, module)
    import ament_index_python.packages as ament

    monkeypatch.setattr(ament, "get_package_share_directory", lambda package: str(ROOT))
    spec = importlib.util.spec_from_file_location("loop_launch_under_test", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    entities = module.generate_launch_description().args[0]
    declared = {e.args[0]: e.kwargs["default_value"] for e in entities
                if type(e).__name__ == "DeclareLaunchArgument"}
    unknown = set(arguments) - set(declared)
    assert not unknown, f"not launch arguments: {unknown}"
    context = types.SimpleNamespace(launch_configurations={**declared, **arguments})
    actions = [a for e in entities if type(e).__name__ == "OpaqueFunction"
               for a in e.kwargs["function"](context)]
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    handlers = [a for a in actions if type(a).__name__ == "RegisterEventHandler"]
    return nodes, handlers


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_launch_file_passes_only_declared_parameters(monkeypatch, case):
    nodes, handlers = _launch(monkeypatch, mode=case["mode"], record=str(case["record"]).lower(),
                              composed=str(case["composed"]).lower(), rt_priority="50",
                              config=str(CONFIG))
    for node in nodes:
        exe = node.kwargs["executable"]
        assert node.kwargs["package"] == "hysteresis_control"
        *files, overrides = node.kwargs["parameters"]
        _check_parameters(exe, overrides)
        for path in files:  # the run's file, checked against every node's table
            node_parameters(path)
        assert files == ([] if exe == "bag_recorder" else [str(CONFIG)]), exe
    # The launch ends with the process that owns time.
    (handler,) = handlers
    plant = handler.args[0].kwargs["target_action"]
    assert plant.kwargs["executable"] == ("composed_loop" if case["composed"] else "actuator_plant")


def test_launch_file_starts_the_description(monkeypatch):
    nodes, _ = _launch(monkeypatch, mode="realtime", duration="7.5", bag_dir="/tmp/b")
    launched = [(n.kwargs["executable"], n.kwargs["parameters"][-1]) for n in nodes]
    described = loop_description(mode="realtime", duration=7.5, record=True, bag_dir="/tmp/b")
    assert launched == [(d.executable, dict(d.parameters)) for d in described]


# --- bringup, with its process start recorded --------------------------------------------

def _bringup_commands(monkeypatch, tmp_path, **options) -> dict[str, list[str]]:
    from hysteresis_control.tools import bringup

    started: dict[str, list[str]] = {}

    class Finished:
        returncode = 0

        def poll(self):
            return 0

    def start(executable, ros_args, env):
        started[executable] = list(ros_args)
        return Finished()

    monkeypatch.setattr(bringup, "_start", start)
    monkeypatch.setattr(bringup, "_supervise", lambda plant, procs, duration: None)
    monkeypatch.setattr(bringup.time, "sleep", lambda s: None)
    parser = argparse.ArgumentParser()
    bringup.add_arguments(parser)
    argv = ["--config", str(CONFIG), "--bag-dir", str(tmp_path), "--run-name", "r"]
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        argv += [flag] if value is True else [] if value is False else [flag, str(value)]
    assert bringup.run(parser.parse_args(argv)) == 0
    return started


def _overrides(ros_args: list[str]) -> dict[str, str]:
    return dict(ros_args[i + 1].split(":=", 1) for i, a in enumerate(ros_args) if a == "-p")


@pytest.mark.parametrize("case", CASES, ids=CASE_IDS)
def test_bringup_starts_the_description(monkeypatch, tmp_path, case):
    options = {"mode": case["mode"], "composed": case["composed"], "no_record": not case["record"],
               "duration": 3.0, "rt_priority": 50}
    started = _bringup_commands(monkeypatch, tmp_path, **options)
    described = loop_description(mode=case["mode"], duration=3.0, record=case["record"],
                                 composed=case["composed"], realtime_priority=50,
                                 bag_dir=str(tmp_path), run_name="r")
    assert list(started) == [d.executable for d in described]  # the same start order
    for d in described:
        expected = {k: (str(v).lower() if isinstance(v, bool) else str(v))
                    for k, v in d.parameters.items()}
        assert _overrides(started[d.executable]) == expected, d.executable
        _check_parameters(d.executable, dict(d.parameters))
