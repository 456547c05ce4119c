"""repair: a bag cut short as a killed recorder leaves it becomes one both outside readers open."""

import shutil
import subprocess
import sys

import numpy as np
import pytest

from hysteresis_control.bag.errors import BagError
from hysteresis_control.bag.inspect import format_report, inspect_bag
from hysteresis_control.bag.reader import read_bag
from hysteresis_control.bag.repair import repair_bag
from hysteresis_control.bag.verify import anyreader_counts, indexed_mcap_counts
from hysteresis_control.bag.writer import write_trajectory


@pytest.fixture
def killed_bag(tmp_path, trajectory):
    """A 3-chunk bag as a SIGKILLed recorder leaves it: no metadata.yaml, file cut mid-chunk."""
    long = {name: np.tile(values, 3) for name, values in trajectory.items() if name != "t"}
    bag = write_trajectory(tmp_path / "run", long, 1e-3, {"mode": "real-time"})
    (bag / "metadata.yaml").unlink()
    (mcap,) = bag.glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.6)])
    return bag


def test_damaged_bag_is_refused_by_both_readers_and_inspect_says_how_to_repair(killed_bag):
    with pytest.raises(Exception):  # noqa: B017 - whatever each reader raises
        anyreader_counts(killed_bag)
    with pytest.raises(Exception):  # noqa: B017
        indexed_mcap_counts(killed_bag)
    assert f"hysteresis-control repair {killed_bag}" in format_report(inspect_bag(killed_bag))


def test_repaired_bag_opens_in_both_readers_with_inspects_counts(killed_bag):
    before = {p.name: p.read_bytes() for p in killed_bag.iterdir()}
    damaged = read_bag(killed_bag)
    counts = {name: t["count"] for name, t in inspect_bag(killed_bag)["summary"]["topics"].items()}
    result = repair_bag(killed_bag)
    assert result.output == killed_bag.with_name("run_repaired")
    assert anyreader_counts(result.output) == counts == result.counts
    assert indexed_mcap_counts(result.output) == counts
    assert {p.name: p.read_bytes() for p in killed_bag.iterdir()} == before   # untouched
    repaired = read_bag(result.output)
    assert repaired.damage is None and repaired.run_info == damaged.run_info
    for name, topic in damaged.topics.items():
        np.testing.assert_array_equal(repaired.topics[name].log_time_ns, topic.log_time_ns)
        if topic.values is not None:
            assert repaired.topics[name].values.tobytes() == topic.values.tobytes()
    assert repaired.topics["/run_info"].offered_qos == damaged.topics["/run_info"].offered_qos


def test_in_place_keeps_a_backup_through_the_command_line(killed_bag):
    before = (next(killed_bag.glob("*.mcap"))).read_bytes()
    done = subprocess.run([sys.executable, "-m", "hysteresis_control", "repair", str(killed_bag),
                           "--in-place"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    backup = killed_bag.with_name("run.bak")
    assert next(backup.glob("*.mcap")).read_bytes() == before
    assert anyreader_counts(killed_bag) == indexed_mcap_counts(killed_bag)
    assert read_bag(killed_bag).damage is None


def test_an_intact_bag_is_left_alone(tmp_path, written_bag):
    bag = tmp_path / "bag"
    shutil.copytree(written_bag, bag)
    with pytest.raises(BagError, match="not damaged"):
        repair_bag(bag)
    assert not (tmp_path / "bag_repaired").exists()
