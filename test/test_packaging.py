"""The dependencies are declared twice, for pip and for rosdep, and the two lists agree.

``requirements.txt`` feeds ``install_requires`` (so ``pip install .`` installs a working
package); ``package.xml`` tells rosdep the same for a ROS 2 workspace. Both are checked
against what the code really imports.
"""

from __future__ import annotations

import ast
import importlib.metadata as md
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: rosdep key of package.xml -> the pip distribution of requirements*.txt that provides it
#: (the ROS message packages and rcl_interfaces come with the rclpy wheels).
ROSDEP_TO_PIP = {
    "rclpy": "ros-jazzy-rclpy",
    "rmw_fastrtps_cpp": "ros-jazzy-rmw-fastrtps-cpp",
    "rosgraph_msgs": "ros-jazzy-rclpy",
    "rcl_interfaces": "ros-jazzy-rclpy",
    "builtin_interfaces": "ros-jazzy-rclpy",
    "std_msgs": "ros-jazzy-common-interfaces",
    "diagnostic_msgs": "ros-jazzy-common-interfaces",
    "ament_index_python": "ros-jazzy-ament-index-python",
    "python3-numpy": "numpy",
    "python3-numba": "numba",
    "python3-scipy": "scipy",
    "python3-matplotlib": "matplotlib",
    "python3-yaml": "pyyaml",
    "python3-rosbags-pip": "rosbags",
    "python3-mcap-pip": "mcap",
    "python3-zstandard": "zstandard",
    "python3-lz4": "lz4",
    "python3-foxglove-sdk-pip": "foxglove-sdk",
    "python3-pytest": "pytest",
    "python3-hypothesis": "hypothesis",
}

#: Python module -> rosdep key, where the two differ (ROS packages share their module's name).
MODULE_TO_ROSDEP = {
    "numpy": "python3-numpy",
    "numba": "python3-numba",
    "scipy": "python3-scipy",
    "matplotlib": "python3-matplotlib",
    "yaml": "python3-yaml",
    "rosbags": "python3-rosbags-pip",
    "mcap": "python3-mcap-pip",
    "zstandard": "python3-zstandard",
    "lz4": "python3-lz4",
    "foxglove": "python3-foxglove-sdk-pip",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
}

#: Only on a full ROS 2 install (``ros2 launch``): in package.xml, not on PyPI.
ROS_ONLY = {"ros2launch", "launch", "launch_ros"}
#: In requirements-test.txt for CI only: the linter, which a ROS build does not run.
LINT_ONLY = {"ruff"}


def _norm(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _requirements(path: Path) -> dict[str, str]:
    """Normalised distribution name -> requirement line, following ``-r`` includes."""
    out = {}
    for raw in path.read_text().splitlines():
        line = raw.split("#", 1)[0].strip()
        if line.startswith("-r"):
            out.update(_requirements(path.parent / line[2:].strip()))
        elif line:
            out[_norm(re.match(r"[A-Za-z0-9._-]+", line).group())] = line
    return out


def _depends(kind: str) -> set[str]:
    return {e.text.strip() for e in ET.parse(ROOT / "package.xml").getroot().iter(kind)}


def _imports(*folders: str) -> set[str]:
    """Top-level names of every absolute import in the Python files under ``folders``."""
    names, local = set(), set()
    for folder in folders:
        for path in (ROOT / folder).rglob("*.py"):
            local.add(path.stem)  # a helper beside the file, imported by plain name
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    names |= {a.name.split(".")[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"hysteresis_control", "__future__"} - local


def _closure(names) -> set[str]:
    """The distributions ``names`` install, with everything they require (no extras)."""
    seen, todo = set(), [_norm(n) for n in names]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        try:
            requires = md.requires(name) or []
        except md.PackageNotFoundError:
            continue
        todo += [_norm(re.match(r"[A-Za-z0-9._-]+", r).group()) for r in requires
                 if "extra ==" not in r]
    return seen


RUNTIME = _requirements(ROOT / "requirements.txt")
TESTING = _requirements(ROOT / "requirements-test.txt")


def test_every_rosdep_key_is_mapped():
    unmapped = (_depends("exec_depend") | _depends("test_depend")) - ROS_ONLY - set(ROSDEP_TO_PIP)
    assert not unmapped, f"add these package.xml keys to ROSDEP_TO_PIP: {sorted(unmapped)}"


def test_package_xml_runtime_dependencies_are_requirements_txt():
    from_xml = {ROSDEP_TO_PIP[k] for k in _depends("exec_depend") - ROS_ONLY}
    assert from_xml == set(RUNTIME)


def test_package_xml_test_dependencies_are_requirements_test_txt():
    from_xml = {ROSDEP_TO_PIP[k] for k in _depends("test_depend")} - set(RUNTIME)
    assert from_xml == set(TESTING) - set(RUNTIME) - LINT_ONLY


@pytest.mark.parametrize("folders, kinds, requirements", [
    pytest.param(("hysteresis_control", "launch"), ("exec_depend",), RUNTIME, id="package"),
    pytest.param(("test", "benchmarks"), ("exec_depend", "test_depend"), TESTING, id="tests"),
])
def test_every_import_is_declared_for_pip_and_rosdep(folders, kinds, requirements):
    declared = set().union(*(_depends(k) for k in kinds))
    installed = _closure(requirements)
    providers = md.packages_distributions()
    for module in sorted(_imports(*folders)):
        key = MODULE_TO_ROSDEP.get(module, module)
        assert key in declared, f"{module}: no <{'/'.join(kinds)}>{key}</> in package.xml"
        if key in ROS_ONLY:
            continue
        dists = {_norm(d) for d in providers.get(module, ())}
        assert dists & installed, f"{module} (from {sorted(dists)}) is not required by pip"


def test_installed_distribution_requires_requirements_txt():
    """``pip install .`` installs what requirements.txt lists (setup.py reads it)."""
    requires = {_norm(re.match(r"[A-Za-z0-9._-]+", r).group()): r.replace(" ", "")
                for r in md.requires("hysteresis_control") or []}
    assert set(requires) == set(RUNTIME)
    for name, line in RUNTIME.items():  # the same version ranges
        spec = re.sub(r"^[A-Za-z0-9._-]+", "", line.replace(" ", ""))
        assert sorted(re.sub(r"^[A-Za-z0-9._-]+", "", requires[name]).split(",")) \
            == sorted(spec.split(",")), name


def test_every_executable_entry_point_loads():
    scripts = {e.name: e for e in md.distribution("hysteresis_control").entry_points
               if e.group == "console_scripts"}
    assert {"hysteresis-control", "actuator_plant", "drnn_compensator", "gnnc_controller",
            "composed_loop", "bag_recorder", "bag_player"} <= set(scripts)
    for entry in scripts.values():
        assert callable(entry.load()), entry.value


def test_installed_parameter_files_are_found_outside_the_source_tree(tmp_path, monkeypatch):
    """After ``pip install .`` (no ament index in a plain virtualenv) the commands' default
    parameter file is the one setup.py installed under ``<prefix>/share/hysteresis_control``."""
    import ament_index_python.packages as ament

    from hysteresis_control import params

    share = tmp_path / "prefix" / "share" / "hysteresis_control" / "config"
    share.mkdir(parents=True)
    shipped = ROOT / "config" / params.DEFAULT_CONFIG
    (share / params.DEFAULT_CONFIG).write_text(shipped.read_text())
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    monkeypatch.setattr(sys, "prefix", str(tmp_path / "prefix"))

    def not_indexed(package):
        raise ament.PackageNotFoundError(package)

    monkeypatch.setattr(ament, "get_package_share_directory", not_indexed)
    assert params.config_dir() == share
    setup = (ROOT / "setup.py").read_text()
    assert '(f"share/{PACKAGE}/config", glob("config/*.yaml"))' in setup
