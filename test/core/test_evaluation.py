"""The evaluation's grids, runs, targets and report, on synthetic results with known answers."""

import json
import math

import pytest

from hysteresis_control.core.evaluation import cases as cs
from hysteresis_control.core.evaluation import compensators as comp
from hysteresis_control.core.evaluation import report as rp
from hysteresis_control.core.evaluation import runner
from hysteresis_control.core.evaluation.runner import Run, RunResult, Settings, run_one
from hysteresis_control.core.evaluation.targets import (
    CellResult,
    assert_targets,
    cells_from,
    missed_targets,
)

OPEN = cs.Case("open", cs.ACTUATORS["backlash_0.3"], cs.OPEN_SIGNALS["triangle"])
CLOSED = cs.Case("closed", cs.ACTUATORS["pi_default"], cs.Spec("shipped"), "example_7_3")


def closed_cell(**errors):
    """A closed-loop cell with the given errors (inf: diverged, None: unavailable)."""
    runs = {}
    for label, e in errors.items():
        fallbacks = 0
        if isinstance(e, tuple):
            e, fallbacks = e
        status = "unavailable" if e is None else ("diverged" if math.isinf(e) else "ok")
        runs[label] = RunResult(CLOSED.id, label, status, math.nan if e is None else e, fallbacks)
    return CellResult(CLOSED, runs)


def by_name(targets):
    return {t.name: t for t in targets}


def test_the_full_grid_has_unique_cells_and_every_case_validates():
    full = cs.grid("full")
    ids = [c.id for c in full]
    assert len(ids) == len(set(ids))
    assert sum(c.mode == "open" for c in full) == len(cs.ACTUATORS) * len(cs.OPEN_SIGNALS)
    # closed loop: every plant × (shipped + each reference + each non-shipped actuator)
    per_plant = 1 + len(cs.CLOSED_REFERENCES) + len(cs.ACTUATORS) - 1
    assert sum(c.mode == "closed" for c in full) == len(cs.PLANTS) * per_plant
    assert {c.id for c in cs.grid("ci")} <= set(ids)
    assert {c.mode for c in cs.grid("full", only="closed")} == {"closed"}
    for case in full:
        runner._nodes(case)  # ParameterError if a case sets a value out of its declared range
    with pytest.raises(ValueError, match="unknown subset"):
        cs.grid("huge")


def test_the_held_out_cases_share_nothing_with_the_grid():
    """No actuator, signal or reference of the hold-out is one of the tuned grid, by name or
    by parameters, and each of its cases validates."""
    held, full = cs.grid("holdout"), cs.grid("full")

    def specs(grid):
        return [s for c in grid for s in (c.actuator, c.signal) if s.params]

    assert not {s.name for s in specs(held)} & {s.name for s in specs(full)}
    tuned = [s.params for s in specs(full)]
    assert not [s.name for s in specs(held) if s.params in tuned]
    for case in held:
        runner._nodes(case)
    assert not {c.id for c in held} & {c.id for c in full}
    assert {c.mode for c in held} == {"open", "closed"}


def test_a_closed_case_changes_one_thing():
    nodes = runner._nodes(CLOSED)
    assert nodes["actuator_plant"]["actuator.model"] == "prandtl_ishlinskii"
    assert nodes["gnnc_controller"]["gnnc.order"] == 3  # example 7.3 otherwise as shipped
    assert nodes["gnnc_controller"]["reference.kind"] == "sine"
    assert CLOSED.column == "act:pi_default" and CLOSED.row == "example_7_3"


def test_open_loop_figure_of_a_known_case():
    # u = w into backlash of width 0.3, slope 1: |w − v| = 0.15 on a triangle of peak 2 once
    # the gap is closed, i.e. 0.15 / 4 = 3.75 % of the range of w.
    r = run_one(Run(OPEN, "none"), Settings(open_duration=15.0))
    assert r.status == "ok" and r.fallbacks == 0
    assert r.error == pytest.approx(3.75, rel=1e-3)  # the sampled peaks fall short of ±2


def test_divergence_and_failures_are_results():
    diverged = run_one(Run(CLOSED, "none"), Settings(closed_duration=1.0, divergence_factor=1e-6))
    assert diverged.status == "diverged" and math.isinf(diverged.error)
    assert "|x| >" in diverged.note and diverged.as_dict()["error"] is None


def test_unavailable_and_failing_compensators_do_not_stop_the_grid(monkeypatch):
    with pytest.raises(comp.Unavailable, match="no_such_rule"):
        comp._drnn("no_such_rule")(None, runner._nodes(OPEN))

    def broken(actuator, nodes):
        raise RuntimeError("boom")

    monkeypatch.setitem(comp.COMPENSATORS, "broken", broken)
    monkeypatch.setitem(comp.COMPENSATORS, "missing", comp._drnn("no_such_rule"))
    results = runner.run_all(runner.runs_for([OPEN], ["broken", "missing"]),
                             Settings(open_duration=1.0), jobs=1)
    assert [r.status for r in results] == ["error", "unavailable"]
    assert "RuntimeError: boom" in results[0].note
    with pytest.raises(ValueError, match="unknown compensator"):
        comp.make_compensator("nope", None, {})


def test_open_loop_target_and_its_miss():
    cell = CellResult(OPEN, {"drnn": RunResult(OPEN.id, "drnn", "ok", 1.2),
                             "thesis": RunResult(OPEN.id, "thesis", "ok", 0.3)})
    (drnn,) = cell.targets("drnn")
    assert drnn.status == "missed" and drnn.miss == pytest.approx(2.4)
    assert cell.targets("thesis")[0].status == "met"
    assert cell.targets("identifier")[0].status == "n/a"


def test_closed_loop_targets_with_known_answers():
    # exact 10× better than gain-matched: all four targets apply; the DRNN misses three
    t = by_name(closed_cell(drnn=2e-3, gain_matched=1e-3, exact=1e-4).targets("drnn"))
    assert t["no_divergence"].status == "met"
    assert t["vs_gain_matched"].status == "missed"
    assert t["vs_gain_matched"].miss == pytest.approx(2.0 / 1.1)
    assert t["vs_exact"].miss == pytest.approx(10.0)
    assert t["where_exact_helps"].miss == pytest.approx(6.0)
    # exactly 5× and a DRNN just under a third of gain-matched: all met
    t = by_name(closed_cell(drnn=3.3e-4, gain_matched=1e-3, exact=2e-4).targets("drnn"))
    assert {x.status for x in t.values()} == {"met"}
    # exact only 2× better: the third-of-gain-matched target does not apply
    t = by_name(closed_cell(drnn=1e-3, gain_matched=1e-3, exact=5e-4).targets("drnn"))
    assert t["where_exact_helps"].status == "n/a" and t["vs_exact"].status == "met"


def test_divergence_fallbacks_and_missing_baselines():
    t = by_name(closed_cell(drnn=math.inf, gain_matched=1e-3, exact=1e-3).targets("drnn"))
    assert t["no_divergence"].status == "missed" and t["vs_gain_matched"].miss == math.inf
    t = by_name(closed_cell(drnn=(1e-3, 3), gain_matched=1e-3, exact=1e-3).targets("drnn"))
    assert t["no_divergence"].status == "missed" and t["no_divergence"].value == 3
    assert t["vs_gain_matched"].status == "met"
    safe = RunResult(CLOSED.id, "drnn", "ok", 0.02, safe_state=12.5)
    (no_divergence, *_) = CellResult(CLOSED, {"drnn": safe}).targets("drnn")
    assert no_divergence.status == "missed" and "safe state at t = 12.50 s" in no_divergence.note
    # a diverged baseline is beaten by any finite error; a missing one gives n/a
    t = by_name(closed_cell(drnn=1.0, gain_matched=math.inf, exact=None).targets("drnn"))
    assert t["vs_gain_matched"].status == "met" and t["vs_gain_matched"].value == 0.0
    assert t["vs_exact"].status == "n/a" and t["where_exact_helps"].status == "n/a"


def test_assert_targets_lists_every_miss():
    good = closed_cell(drnn=3e-4, gain_matched=1e-3, exact=2e-4)
    bad = closed_cell(drnn=2e-3, gain_matched=1e-3, exact=1e-4)
    assert_targets([good], "drnn")
    with pytest.raises(AssertionError, match=r"misses 3 target\(s\)") as err:
        assert_targets([good, bad], "drnn")
    assert "vs_exact: 20 > 2 (10×)" in str(err.value)
    no_exact = closed_cell(drnn=3e-4, gain_matched=1e-3, exact=None)
    assert [t.name for _, t in missed_targets([no_exact])] == ["vs_exact"]
    assert missed_targets([no_exact], allow_na=True) == []


def test_cells_group_runs_by_case():
    results = [RunResult(OPEN.id, "none", "ok", 1.0), RunResult(CLOSED.id, "none", "ok", 2.0),
               RunResult(OPEN.id, "drnn", "ok", 0.1)]
    cells = cells_from([CLOSED, OPEN], results)
    assert [c.case for c in cells] == [CLOSED, OPEN] and set(cells[1].runs) == {"none", "drnn"}


def test_report_files_and_schema(tmp_path):
    bad = closed_cell(drnn=math.inf, gain_matched=1e-3, exact=1e-4, none=2e-3)
    open_cell = CellResult(OPEN, {"drnn": RunResult(OPEN.id, "drnn", "ok", 1.2),
                                  "none": RunResult(OPEN.id, "none", "ok", 3.75)})
    report = rp.Report([open_cell, bad], ["drnn", "exact", "gain_matched", "none"], ["drnn"],
                       Settings().as_dict(), {"runtime_s": 1.0})
    paths = rp.write_report(report, tmp_path)
    assert [p.name for p in paths] == ["evaluation.json", "evaluation.md", "open_loop.png",
                                       "closed_loop.png"]
    assert all(p.stat().st_size > 0 for p in paths)
    doc = json.loads(paths[0].read_text())
    assert doc["schema"] == rp.SCHEMA and len(doc["cells"]) == 2
    drnn = doc["cells"][1]["runs"]["drnn"]
    assert drnn["error"] is None and drnn["status"] == "diverged"
    assert doc["summary"]["drnn"]["closed"]["no_divergence"] == {"met": 0, "missed": 1, "n/a": 0}
    assert doc["summary"]["drnn"]["open"]["open_0.5%"]["missed"] == 1
    md = paths[1].read_text()
    assert "| backlash_0.3 / triangle | 2.4× |" in md and "**div**" in md
