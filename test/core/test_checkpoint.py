"""Checkpoints round-trip exactly and refuse anything damaged or foreign."""

import json

import numpy as np
import pytest

from hysteresis_control.core.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from hysteresis_control.core.gnnc import GaussianNetworkController


def test_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(1)
    state = {"c_hat": rng.normal(size=961), "h_hat": np.array(0.7), "nested": {"a": [1.5, 2.5]}}
    path = save_checkpoint(tmp_path / "w.json", "gnnc", state)
    back = load_checkpoint(path, "gnnc")
    np.testing.assert_array_equal(np.asarray(back["c_hat"]), state["c_hat"])
    assert back["nested"] == {"a": [1.5, 2.5]}


def test_a_controller_warm_starts_from_its_checkpoint(tmp_path):
    a = GaussianNetworkController()
    for k in range(500):
        a.step(np.sin(k * 1e-3), 0.9 * np.sin(k * 1e-3))
    path = save_checkpoint(tmp_path / "g.json", "gnnc", a.state_dict())
    b = GaussianNetworkController()
    b.load_state_dict(load_checkpoint(path, "gnnc"))
    np.testing.assert_array_equal(b.state_dict()["c_hat"], a.state_dict()["c_hat"])


@pytest.mark.parametrize("damage, reason", [
    (lambda p: p.write_bytes(p.read_bytes()[:-20]), "not a readable"),
    (lambda p: p.write_text(p.read_text().replace("0.5", "0.6")), "checksum"),
    (lambda p: p.write_text(json.dumps({"x": 1})), "not a hysteresis_control checkpoint"),
])
def test_damaged_files_are_refused(tmp_path, damage, reason):
    path = save_checkpoint(tmp_path / "w.json", "drnn", {"w": [0.5, 1.0]})
    damage(path)
    with pytest.raises(CheckpointError, match=reason):
        load_checkpoint(path, "drnn")


def test_wrong_kind_and_missing_file_are_refused(tmp_path):
    path = save_checkpoint(tmp_path / "w.json", "drnn", {"w": [0.5]})
    with pytest.raises(CheckpointError, match="expected 'gnnc'"):
        load_checkpoint(path, "gnnc")
    with pytest.raises(CheckpointError, match="no such file"):
        load_checkpoint(tmp_path / "none.json", "drnn")


def test_empty_history_slots_survive_and_a_failed_write_leaves_no_file(tmp_path):
    path = save_checkpoint(tmp_path / "w.json", "drnn", {"hist": [float("nan"), 1.0]})
    assert np.isnan(load_checkpoint(path, "drnn")["hist"][0])
    with pytest.raises(TypeError):
        save_checkpoint(tmp_path / "x.json", "drnn", {"w": object()})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.json"]
