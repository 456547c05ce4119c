"""The package installs in the layout ``ros2 run`` expects, and its executables run from there.

This does what colcon does for an ament_python package (``setup.py install`` into a
prefix), then resolves executables exactly as ``ros2 run`` does: the package prefix
from the ament index, then ``lib/<package>/<executable>``.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix, get_package_share_directory

ROOT = Path(__file__).resolve().parents[2]
EXECUTABLES = (
    "actuator_plant",
    "drnn_compensator",
    "drnn_identifier",
    "gnnc_controller",
    "composed_loop",
    "bag_recorder",
    "bag_player",
)


@pytest.fixture(scope="module")
def prefix(tmp_path_factory):
    base = tmp_path_factory.mktemp("colcon")
    subprocess.run(
        [
            sys.executable,
            "setup.py",
            "-q",
            "build",
            "--build-base",
            str(base / "build"),
            "install",
            "--prefix",
            str(base / "install"),
            "--single-version-externally-managed",
            "--record",
            str(base / "record.txt"),
        ],
        cwd=ROOT,
        check=True,
        capture_output=True,
    )
    install = base / "install"
    old = os.environ.get("AMENT_PREFIX_PATH")
    os.environ["AMENT_PREFIX_PATH"] = str(install)
    yield install
    if old is None:
        del os.environ["AMENT_PREFIX_PATH"]
    else:
        os.environ["AMENT_PREFIX_PATH"] = old


def ros2_run_path(package: str, executable: str) -> Path:
    """What ``ros2 run package executable`` executes."""
    return Path(get_package_prefix(package)) / "lib" / package / executable


def run_env(install: Path) -> dict:
    site = (
        install
        / "lib"
        / f"python{sys.version_info.major}.{sys.version_info.minor}"
        / "site-packages"
    )
    return {**os.environ, "PYTHONPATH": str(site), "AMENT_PREFIX_PATH": str(install)}


def test_every_executable_is_where_ros2_run_looks(prefix):
    assert Path(get_package_prefix("hysteresis_control")) == prefix
    for name in EXECUTABLES:
        path = ros2_run_path("hysteresis_control", name)
        assert path.is_file() and os.access(path, os.X_OK), name


def test_share_holds_package_xml_config_and_launch(prefix):
    share = Path(get_package_share_directory("hysteresis_control"))
    assert (share / "package.xml").is_file()
    assert {p.name for p in (share / "config").glob("*.yaml")} >= {
        "example_7_1.yaml",
        "example_7_2.yaml",
        "example_7_3.yaml",
        "example_7_4.yaml",
        "backlash.yaml",
    }
    assert (share / "launch" / "loop.launch.py").is_file()


def test_installed_executable_runs_with_params_file(prefix):
    share = Path(get_package_share_directory("hysteresis_control"))
    exe = ros2_run_path("hysteresis_control", "composed_loop")
    done = subprocess.run(
        [
            str(exe),
            "--ros-args",
            "--params-file",
            str(share / "config" / "example_7_1.yaml"),
            "-p",
            "duration:=0.2",
            "-p",
            "start_delay:=0.0",
        ],
        env=run_env(prefix),
        capture_output=True,
        text=True,
        timeout=120,
        cwd="/",
    )
    assert done.returncode == 0, done.stderr
    assert '"steps": 200' in done.stderr + done.stdout


def test_installed_executable_rejects_bad_parameter_by_name(prefix):
    exe = ros2_run_path("hysteresis_control", "actuator_plant")
    done = subprocess.run(
        [str(exe), "--ros-args", "-p", "actuator.c:=oops"],
        env=run_env(prefix),
        capture_output=True,
        text=True,
        timeout=60,
        cwd="/",
    )
    assert done.returncode == 2
    assert "actuator.c" in done.stderr and "oops" in done.stderr
