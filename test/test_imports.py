"""Imports point one way: core knows no ROS and no other layer, nodes never reach into the
command-line tools, the topic contract loads without rclpy, and no modules import each other
in a circle. Read from the source (every import, also those inside functions), not by importing."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parents[1] / "hysteresis_control"
ROS = ("rclpy", "rcl_interfaces", "rosidl_runtime_py", "rosbags", "mcap", "mcap_ros2")


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, top_level_only: bool = False) -> set[str]:
    """Absolute names of the modules ``path`` imports (relative imports resolved)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text(), str(path))
    nodes = tree.body if top_level_only else ast.walk(tree)
    found = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            found.add(base)
            found |= {f"{base}.{alias.name}" for alias in node.names}
    return found


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_ros(name: str) -> bool:
    top = name.split(".")[0]
    return top in ROS or top.endswith(("_msgs", "_interfaces"))


def _layer(name: str) -> str:
    return name.split(".")[1] if name.count(".") else ""


@pytest.mark.parametrize("module", [m for m in MODULES if _layer(m) == "core"])
def test_core_imports_no_ros_and_no_other_layer(module):
    imported = _imports(MODULES[module])
    assert not [n for n in imported if _is_ros(n)], module
    assert not [n for n in imported if n.startswith("hysteresis_control.")
                and _layer(n) in ("nodes", "tools", "bag", "view")], module


@pytest.mark.parametrize("module", [m for m in MODULES if _layer(m) == "nodes"])
def test_nodes_never_import_the_tools(module):
    assert not [n for n in _imports(MODULES[module]) if n.startswith("hysteresis_control.tools")]


def test_the_topic_contract_loads_without_ros():
    assert not [n for n in _imports(MODULES["hysteresis_control.topics"], top_level_only=True)
                if _is_ros(n)]


def test_no_import_cycles():
    graph = {m: {n for n in _imports(p, top_level_only=True) if n in MODULES and n != m}
             for m, p in MODULES.items()}
    done: set[str] = set()

    def visit(module: str, path: list[str]) -> None:
        if module in path:
            cycle = path[path.index(module):] + [module]
            # A package's __init__ importing its own modules is not a cycle between modules.
            if not all(c.startswith(cycle[0] + ".") or c == cycle[0] for c in cycle):
                pytest.fail(" -> ".join(cycle))
            return
        if module in done:
            return
        for imported in graph[module]:
            visit(imported, [*path, module])
        done.add(module)

    for module in graph:
        visit(module, [])
