"""``hysteresis-control evaluate --subset ci``: the report files, their schema, and targets
that follow from the runs' own figures."""

import json
import math

import pytest

from hysteresis_control.cli import main
from hysteresis_control.core.evaluation import cases, targets
from hysteresis_control.core.evaluation.compensators import COMPENSATORS, LEARNED
from hysteresis_control.core.evaluation.report import SCHEMA

RUN_KEYS = {"case_id", "compensator", "status", "error", "fallbacks", "safe_state", "saturated",
            "note", "log", "seconds", "cpu_seconds"}
TARGET_KEYS = {"name", "status", "value", "bound", "miss", "note"}


@pytest.fixture(scope="module")
def ci_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("evaluation")
    status = main(["evaluate", "--subset", "ci", "--out", str(out), "--quiet"])
    return status, out


def error(run):
    return math.inf if run["error"] is None else run["error"]


def test_ci_subset_writes_the_report(ci_report):
    status, out = ci_report
    assert status == 0, (out / "evaluation.md").read_text()  # no run raised
    for name in ("evaluation.json", "evaluation.md", "open_loop.png", "closed_loop.png"):
        assert (out / name).stat().st_size > 0
    doc = json.loads((out / "evaluation.json").read_text())
    assert doc["schema"] == SCHEMA
    assert doc["compensators"] == list(COMPENSATORS) and doc["learned"] == list(LEARNED)
    assert doc["meta"]["command"].startswith("hysteresis-control evaluate --subset ci")
    assert doc["meta"]["runs"] == len(cases.grid("ci")) * len(COMPENSATORS)
    assert [c["id"] for c in doc["cells"]] == [c.id for c in cases.grid("ci")]
    for cell in doc["cells"]:
        assert set(cell["runs"]) == set(COMPENSATORS)
        for run in cell["runs"].values():
            assert set(run) == RUN_KEYS
            assert run["status"] in ("ok", "diverged", "unavailable")
            assert (run["error"] is None) == (run["status"] != "ok")
        for label in LEARNED:
            assert all(set(t) == TARGET_KEYS for t in cell["targets"][label])
    # the shipped loop of example 7.1 and the exact inverses of the models run here
    assert {c["id"]: c["runs"]["exact"]["status"] for c in doc["cells"]} == dict.fromkeys(
        (c.id for c in cases.grid("ci")), "ok")


def test_ci_targets_follow_from_the_figures(ci_report):
    _, out = ci_report
    doc = json.loads((out / "evaluation.json").read_text())
    for cell in doc["cells"]:
        runs = cell["runs"]
        for label in LEARNED:
            got = {t["name"]: t for t in cell["targets"][label]}
            own = runs[label]
            if own["status"] in ("unavailable", "error"):
                assert {t["status"] for t in got.values()} == {targets.NA}
                continue
            if cell["mode"] == "open":
                assert got["open_0.5%"]["status"] == ("met" if error(own) <= 0.5 else "missed")
                continue
            diverged = (own["status"] == "diverged" or own["fallbacks"] > 0
                        or own["safe_state"] is not None)
            assert got["no_divergence"]["status"] == ("missed" if diverged else "met")
            e, gm, ex = error(own), error(runs["gain_matched"]), error(runs["exact"])
            ratio = e / gm if math.isfinite(e) else math.inf
            assert got["vs_gain_matched"]["status"] == ("met" if ratio <= 1.1 else "missed")
            if math.isfinite(ratio):
                assert got["vs_gain_matched"]["value"] == pytest.approx(ratio)
            assert got["vs_exact"]["status"] == ("met" if e <= 2 * ex else "missed")
            helps = got["where_exact_helps"]["status"]
            assert (helps == targets.NA) == (not ex * 5 <= gm)
            if helps != targets.NA:
                assert helps == ("met" if e <= gm / 3 else "missed")


def test_the_default_meets_the_closed_loop_targets_and_beats_doing_nothing_open_loop(ci_report):
    """The acceptance check on the CI cells: behind the GNNC the default compensator meets
    every closed-loop target; open loop it is never worse than the gain-matched pass-through,
    and it meets the 0.5 % target on the thesis's Duhem loop (the backlash's triangle, a
    reversal within one sample, misses it: see docs/evaluation.md)."""
    _, out = ci_report
    doc = json.loads((out / "evaluation.json").read_text())
    for cell in doc["cells"]:
        runs = cell["runs"]
        if cell["mode"] == "closed":
            statuses = {t["name"]: t["status"] for t in cell["targets"]["drnn"]}
            assert set(statuses.values()) <= {targets.MET, targets.NA}, (cell["id"], statuses)
        else:
            assert error(runs["drnn"]) <= error(runs["gain_matched"]), cell["id"]
    duhem = next(c for c in doc["cells"] if c["id"] == "open/duhem_thesis/sine_a1")
    assert duhem["targets"]["drnn"][0]["status"] == targets.MET, duhem["targets"]["drnn"]
