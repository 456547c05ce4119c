"""Chapter 4/5 reproduction functions: short runs, JSON-able results, PNG figures."""

import json

import pytest

from hysteresis_control.tools.reproduce import chapter4, chapter5


def test_table_4_1_short_run_is_jsonable_and_accurate():
    res = chapter4.run_table_4_1(amplitudes=(1,), periods=1.0, record=True)
    json.dumps(res)
    rows = {(r["variant"], r["config"]): r for r in res["rows"]}
    assert set(rows) == {("adaptive", "thesis"), ("adaptive", "normalised"),
                         ("fixed", "thesis"), ("fixed", "normalised")}
    assert rows[("fixed", "thesis")]["thesis_percent"] == 0.11
    for r in rows.values():
        assert r["finite"] and r["max_error_percent"] < 0.1


def test_chapter5_short_runs_rank_methods():
    res = chapter5.run_residual_table(amplitudes=(2,), signals=("sine",), periods=1.0)
    json.dumps(res)
    by = {r["method"]: r["residual_percent"] for r in res["rows"]}
    assert by["inverse"] < 0.01
    assert by["normalised"] <= chapter5.TARGET_PERCENT
    assert by["none"] > 10.0
    assert by["normalised"] < by["thesis"]


def test_divergence_check_a8_short():
    res = chapter5.run_divergence_check(amplitudes=(8,), signals=("sine",), periods=0.5)
    assert all(res["bounded_and_finite"].values())


def test_plots_write_pngs(tmp_path):
    r4 = chapter4.run_table_4_1(amplitudes=(1,), periods=0.3, record=True)
    p4 = chapter4.plot_chapter4(r4, tmp_path)
    r5 = chapter5.run_residual_table(amplitudes=(1,), signals=("sine",), methods=("normalised",),
                                     periods=0.3, record=True)
    p5 = chapter5.plot_chapter5(r5, tmp_path)
    assert len(p4) == 5 and len(p5) == 1
    for p in p4 + p5:
        assert p.suffix == ".png" and p.stat().st_size > 1000


def test_unknown_names_rejected():
    with pytest.raises(ValueError):
        chapter5.make_compensator("magic")
    with pytest.raises(ValueError):
        chapter4.run_identification(1.0, config="magic")
