"""The report of one evaluation: JSON (every figure), markdown (tables), heat maps (PNG).

JSON schema (``SCHEMA``)::

    {"schema": "hysteresis_control.evaluate/1",
     "meta": {"command", "subset", "only", "jobs", "runs", "started_utc", "runtime_s",
              "cpu_s", "machine": {...}},
     "settings": {open_duration, open_window, closed_duration, closed_settle,
                  divergence_factor, open_target_percent, ...},
     "compensators": [label, ...], "learned": [label, ...],
     "summary": {label: {"open": {met, missed, n/a}, "closed": {target: {met, missed, n/a}}}},
     "cells": [{"id", "mode", "plant", "actuator", "signal", "row", "column",
                "runs": {label: {case_id, compensator, status, error, fallbacks,
                                 safe_state, saturated, note, log, seconds, cpu_seconds}},
                "targets": {label: [{name, status, value, bound, miss, note}, ...]}}, ...]}

``error``, ``safe_state`` and the targets' numbers are null where not finite (a diverged run,
no safe state).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import targets as tg
from .targets import CellResult

__all__ = ["SCHEMA", "Report", "summarise", "summary_markdown", "markdown", "heatmap",
           "write_report"]

SCHEMA = "hysteresis_control.evaluate/1"


@dataclass
class Report:
    """Everything one evaluation produced."""

    cells: list[CellResult]
    compensators: list[str]
    learned: list[str]
    settings: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)

    def mode(self, mode: str) -> list[CellResult]:
        return [c for c in self.cells if c.case.mode == mode]

    def as_dict(self) -> dict[str, Any]:
        return {"schema": SCHEMA, "meta": self.meta, "settings": self.settings,
                "compensators": self.compensators, "learned": self.learned,
                "summary": summarise(self.cells, self.learned),
                "cells": [c.as_dict(self.learned) for c in self.cells]}


def summarise(cells: Iterable[CellResult], learned: Iterable[str]) -> dict[str, dict]:
    """Per learning compensator: counts of met / missed / n/a per mode and target."""
    cells = list(cells)
    out: dict[str, dict] = {}
    for label in learned:
        counts: dict[str, dict[str, dict[str, int]]] = {}
        for cell in cells:
            for t in cell.targets(label):
                per = counts.setdefault(cell.case.mode, {}).setdefault(
                    t.name, {tg.MET: 0, tg.MISSED: 0, tg.NA: 0})
                per[t.status] += 1
        out[label] = counts
    return out


# ----------------------------------------------------------------------------- markdown
def _figure(result) -> str:
    """A run's figure for a table: the number, or what stopped it."""
    if result is None:
        return "–"
    if result.status == "ok":
        marks = ([f"{result.fallbacks} fb"] if result.fallbacks else []) + (
            [f"safe {result.safe_state:.1f} s"] if not math.isnan(result.safe_state) else [])
        return f"{result.error:.3g}" + (f" ({', '.join(marks)})" if marks else "")
    return {"diverged": "**div**", "unavailable": "n/a", "error": "**err**"}[result.status]


def _verdict(targets: list[tg.Target]) -> str:
    """Targets of one compensator on one cell: ✓, or the misses with their factors."""
    missed = [t for t in targets if t.status == tg.MISSED]
    if missed:
        return " · ".join(f"{_SHORT[t.name]} {_times(t.miss)}".strip() for t in missed)
    if all(t.status == tg.NA for t in targets):
        return "n/a"
    return "✓"


def _times(x: float) -> str:
    return "∞×" if math.isinf(x) else f"{x:.3g}×"


_SHORT = {"open_0.5%": "", "no_divergence": "div", "vs_gain_matched": "gm",
          "vs_exact": "ex", "where_exact_helps": "5×"}


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return (["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
            + ["| " + " | ".join(r) + " |" for r in rows])


def summary_markdown(report: Report) -> str:
    """The summary table: per learning compensator, cells meeting each target."""
    return "\n".join(_summary_lines(report))


def _summary_lines(report: Report) -> list[str]:
    summary = summarise(report.cells, report.learned)
    names = [n for n in ("open_0.5%", "no_divergence", "vs_gain_matched", "vs_exact",
                         "where_exact_helps")
             if any(n in per for label in summary.values() for per in label.values())]
    rows = []
    for label in report.learned:
        row = [label]
        for name in names:
            mode = "open" if name == "open_0.5%" else "closed"
            c = summary[label].get(mode, {}).get(name)
            row.append("–" if c is None else
                       f"{c[tg.MET]}/{c[tg.MET] + c[tg.MISSED]}" + (f" ({c[tg.NA]} n/a)"
                                                                    if c[tg.NA] else ""))
        rows.append(row)
    return _table(["compensator", *(f"{n} met" for n in names)], rows)


def _mode_lines(report: Report, mode: str) -> list[str]:
    cells = report.mode(mode)
    if not cells:
        return []
    s = report.settings
    if mode == "open":
        title = (f"## Open loop: max |w − v| over the last {100 * s['open_window']:g} % of "
                 f"{s['open_duration']:g} s, % of the range of w (target <= "
                 f"{tg.OPEN_PERCENT:g} %)")
    else:
        title = (f"## Closed loop: max |x − x_d| for t >= {s['closed_settle']:g} s of "
                 f"{s['closed_duration']:g} s")
    lines = [title, ""]
    lines += _table(["cell", *report.compensators],
                    [[f"{c.case.row} / {c.case.column}",
                      *(_figure(c.runs.get(k)) for k in report.compensators)] for c in cells])
    lines += ["", "Targets per cell (✓: all met; else the missed ones and value/bound"
              + ("" if mode == "open" else "; div: diverged or fell back, gm: <= "
                 f"{tg.VS_GAIN_MATCHED:g}× gain_matched, ex: <= {tg.VS_EXACT:g}× exact, 5×: "
                 f"<= gain_matched/{tg.LEARNED_GAIN:g} where exact <= "
                 f"gain_matched/{tg.EXACT_GAIN:g}") + "):", ""]
    learned = [k for k in report.learned if k in report.compensators]
    lines += _table(["cell", *learned],
                    [[f"{c.case.row} / {c.case.column}",
                      *(_verdict(c.targets(k)) for k in learned)] for c in cells])
    return lines + [""]


def markdown(report: Report) -> str:
    """The report as markdown: meta, summary, then one figure table and one target table
    per mode, and the notes of every run that did not give a figure."""
    m = report.meta
    lines = ["# `hysteresis-control evaluate` report", "",
             f"* command: `{m.get('command', '')}`",
             f"* machine: {m.get('machine', {}).get('description', '')}",
             f"* started {m.get('started_utc', '')}, runtime {m.get('runtime_s', math.nan):.1f} s "
             f"with {m.get('jobs', '')} worker(s), {m.get('runs', '')} runs; CPU time of the runs "
             f"{m.get('cpu_s', math.nan):.1f} s (the wall time on idle cores, divided by the "
             "workers)", "",
             "## Summary: cells meeting each target", ""]
    lines += _summary_lines(report) + [""]
    for mode in ("open", "closed"):
        lines += _mode_lines(report, mode)
    notes = [f"* {r.case_id} {r.compensator}: {r.status} — {r.note}" for c in report.cells
             for r in c.runs.values() if r.status != "ok"]
    if notes:
        lines += ["## Runs without a figure", "", *notes, ""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- heat maps
def _axes(cells: list[CellResult]) -> tuple[list[str], list[str]]:
    """The heat map's row and column labels, in the order of the cells."""
    return (list(dict.fromkeys(c.case.row for c in cells)),
            list(dict.fromkeys(c.case.column for c in cells)))


def _matrix(cells: list[CellResult], label: str, scale) -> tuple[np.ndarray, np.ndarray]:
    """``scale(cell, error)`` of ``label``'s runs on the (rows × columns) grid, NaN where it
    has none, and the mask of its diverged runs."""
    rows, cols = _axes(cells)
    values = np.full((len(rows), len(cols)), np.nan)
    diverged = np.zeros(values.shape, dtype=bool)
    for c in cells:
        r = c.runs.get(label)
        at = rows.index(c.case.row), cols.index(c.case.column)
        if r is not None and r.status == "ok":
            values[at] = scale(c, r.error)
        diverged[at] = r is not None and r.diverged
    return values, diverged


def heatmap(path: Path, cells: list[CellResult], labels: list[str], title: str, scale,
            colour_label: str, threshold: float) -> None:
    """One panel per compensator: rows × columns of the cells, colour log10 of ``scale(cell,
    error)`` (darkest red beyond the scale); a white dot marks cells at or below ``threshold``,
    a black × diverged runs, grey no figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(labels)
    ncols = min(n, 2)
    nrows = math.ceil(n / ncols)
    rows, cols = _axes(cells)
    panel = (max(2.5, 0.3 * len(cols)), max(1.2, 0.3 * len(rows)))
    fig, axes = plt.subplots(nrows, ncols, squeeze=False, sharex=True, sharey=True,
                             layout="constrained",
                             figsize=(panel[0] * ncols + 2.5, (panel[1] + 0.4) * nrows + 1.5))
    cmap = matplotlib.colormaps["RdYlGn_r"].with_extremes(bad="lightgrey")
    norm = matplotlib.colors.TwoSlopeNorm(vmin=math.log10(threshold) - 2,
                                          vcenter=math.log10(threshold),
                                          vmax=math.log10(threshold) + 2)
    image = None
    for ax, label in zip(axes.flat, labels):
        values, diverged = _matrix(cells, label, scale)
        with np.errstate(divide="ignore"):
            logged = np.log10(np.maximum(values, 1e-300))
        image = ax.imshow(np.ma.masked_invalid(np.where(diverged, norm.vmax, logged)),
                          cmap=cmap, norm=norm, aspect="auto")
        met = np.argwhere(values <= threshold)
        ax.scatter(met[:, 1], met[:, 0], s=6, c="white", marker="o")
        lost = np.argwhere(diverged)
        ax.scatter(lost[:, 1], lost[:, 0], s=14, c="black", marker="x")
        ax.set_title(label, fontsize=9)
        ax.set_xticks(range(len(cols)), cols, rotation=90, fontsize=6)
        ax.set_yticks(range(len(rows)), rows, fontsize=6)
        ax.label_outer()
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=10)
    fig.colorbar(image, ax=axes, label=colour_label, extend="both", shrink=0.8)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _closed_scale(cell: CellResult, error: float) -> float:
    """e / e(gain_matched): 0 against a diverged baseline, NaN without one."""
    base = cell.runs.get("gain_matched")
    if base is not None and base.diverged:
        return 0.0
    if base is None or base.status != "ok" or not base.error > 0.0:
        return math.nan
    return error / base.error


def write_report(report: Report, out: Path) -> list[Path]:
    """``evaluation.json``, ``evaluation.md`` and a heat map per mode present into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "evaluation.json", out / "evaluation.md"]
    paths[0].write_text(json.dumps(report.as_dict(), indent=1, allow_nan=False) + "\n")
    paths[1].write_text(markdown(report))
    if report.mode("open"):
        paths.append(out / "open_loop.png")
        heatmap(paths[-1], report.mode("open"), report.compensators,
                "open loop: max |w − v| (last 40 %), % of range of w; dot: <= 0.5 %; "
                "×: diverged",
                lambda cell, e: e, "log10 % of range", tg.OPEN_PERCENT)
    if report.mode("closed"):
        paths.append(out / "closed_loop.png")
        heatmap(paths[-1], report.mode("closed"), report.compensators,
                "closed loop: max |x − x_d| / gain_matched's; dot: <= 1.1; ×: diverged",
                _closed_scale, "log10 e / e(gain_matched)", tg.VS_GAIN_MATCHED)
    return paths
