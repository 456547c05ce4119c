"""Learned weights survive a restart; a damaged checkpoint is refused and the node starts cold."""

import json
import subprocess

from hysteresis_control.core.checkpoint import load_checkpoint
from loop_harness import CONFIG, start


def run_composed(tmp_path, *extra, duration=0.8):
    files = tmp_path / "checkpoints.yaml"
    files.write_text(f"""
/**/gnnc_controller:
  ros__parameters:
    checkpoint.file: {tmp_path / 'gnnc.json'}
    checkpoint.period: 0.2
/**/drnn_compensator:
  ros__parameters:
    checkpoint.file: {tmp_path / 'drnn.json'}
    checkpoint.period: 0.2
""")
    proc = start(
        "composed_loop",
        "--params-file",
        str(CONFIG / "example_7_1.yaml"),
        "--params-file",
        str(files),
        "-p",
        f"duration:={duration}",
        "-p",
        "start_delay:=0.0",
        *extra,
    )
    try:
        out, _ = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    assert proc.returncode == 0, out
    return out


def test_weights_are_saved_and_a_restart_warm_starts_from_them(tmp_path):
    out = run_composed(tmp_path)
    gnnc = load_checkpoint(tmp_path / "gnnc.json", "gnnc")
    drnn = load_checkpoint(tmp_path / "drnn.json", "drnn")
    assert any(c != 0.0 for c in gnnc["c_hat"]), "the controller learned nothing?"
    assert "warm start" not in out
    out = run_composed(tmp_path)
    assert out.count("warm start from checkpoint") == 2, out
    # The second run continued from the first: its saved weights differ from the first run's.
    assert load_checkpoint(tmp_path / "drnn.json", "drnn") != drnn


def test_damaged_checkpoint_is_refused_and_the_node_starts_cold(tmp_path):
    run_composed(tmp_path)
    path = tmp_path / "gnnc.json"
    doc = json.loads(path.read_text())
    doc["state"]["h_hat"] = 42.0  # an edit the checksum does not cover
    path.write_text(json.dumps(doc))
    out = run_composed(tmp_path)
    assert "checksum mismatch" in out and "starting cold" in out, out
    assert "warm start from checkpoint" in out  # the compensator's file was intact
    load_checkpoint(path, "gnnc")  # the cold run wrote a fresh, valid checkpoint
