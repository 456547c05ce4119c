"""The targets of issue 12, per cell and per learning compensator, and how far each misses.

Open loop (every actuator × signal)
    ``open_0.5%``: max |w − v| <= 0.5 % of the range of w.
Closed loop (every plant × change), for a learning compensator C
    ``no_divergence``: the loop stayed bounded, never entered its safe state (tracking error
    beyond its bound) and C never fell back to pass-through;
    ``vs_gain_matched``: e(C) <= 1.1 × e(gain-matched pass-through);
    ``vs_exact``: e(C) <= 2 × e(exact inverse of the actuator model);
    ``where_exact_helps``: where e(exact) <= e(gain-matched)/5, e(C) <= e(gain-matched)/3
    (elsewhere not applicable).

A :class:`Target` carries the achieved ``value`` and its ``bound``; ``miss`` = value/bound is
how many times over the bound it is (> 1 when missed). A target whose inputs are missing (a
compensator unavailable, a run that failed) is ``n/a``. A diverged run's error is infinite:
it misses every ratio target, and a baseline that diverged is beaten by any finite error.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from .cases import Case
from .runner import RunResult

__all__ = ["Target", "CellResult", "OPEN_PERCENT", "cells_from", "missed_targets",
           "assert_targets"]

#: Open loop: max |w − v| as % of the range of w.
OPEN_PERCENT = 0.5
#: Closed loop: e(C) <= this × e(gain-matched).
VS_GAIN_MATCHED = 1.1
#: Closed loop: e(C) <= this × e(exact).
VS_EXACT = 2.0
#: Where e(exact) <= e(gain-matched) / EXACT_GAIN, e(C) <= e(gain-matched) / LEARNED_GAIN.
EXACT_GAIN, LEARNED_GAIN = 5.0, 3.0

MET, MISSED, NA = "met", "missed", "n/a"


@dataclass(frozen=True)
class Target:
    """One target of one compensator on one cell.

    Attributes
    ----------
    name : str
    status : {"met", "missed", "n/a"}
    value, bound : float
        The achieved figure and the largest value that meets the target (NaN if n/a).
    note : str
        Why n/a, or what the figure is.
    """

    name: str
    status: str
    value: float = math.nan
    bound: float = math.nan
    note: str = ""

    @property
    def miss(self) -> float:
        """value / bound: > 1 by how many times the target is missed (NaN if n/a)."""
        if self.status == NA:
            return math.nan
        if self.bound == 0.0:
            return 1.0 if self.value == 0.0 else math.inf
        return self.value / self.bound

    def as_dict(self) -> dict:
        def finite(x: float) -> float | None:
            return x if math.isfinite(x) else None
        return {"name": self.name, "status": self.status, "value": finite(self.value),
                "bound": finite(self.bound), "miss": finite(self.miss), "note": self.note}


def _checked(name: str, value: float, bound: float, note: str = "") -> Target:
    return Target(name, MET if value <= bound else MISSED, value, bound, note)


def _ratio(a: float, b: float) -> float:
    """a / b with inf/inf = inf (a diverged run is never better), x/inf = 0, 0/0 = 1."""
    if math.isinf(a):
        return math.inf
    if b == 0.0:
        return 1.0 if a == 0.0 else math.inf
    return a / b


def _usable(result: RunResult | None) -> bool:
    return result is not None and result.status in ("ok", "diverged")


@dataclass(frozen=True)
class CellResult:
    """Every compensator's run on one case, and the targets that follow from them."""

    case: Case
    runs: Mapping[str, RunResult]

    def targets(self, label: str) -> list[Target]:
        """The targets of the learning compensator ``label`` on this cell (module docstring)."""
        own = self.runs.get(label)
        if self.case.mode == "open":
            if not _usable(own):
                return [Target("open_0.5%", NA, note=_why(label, own))]
            return [_checked("open_0.5%", own.error, OPEN_PERCENT, "% of the range of w")]
        if not _usable(own):
            return [Target(n, NA, note=_why(label, own)) for n in
                    ("no_divergence", "vs_gain_matched", "vs_exact", "where_exact_helps")]
        return [_no_divergence(own),
                self._versus("vs_gain_matched", own, "gain_matched", VS_GAIN_MATCHED),
                self._versus("vs_exact", own, "exact", VS_EXACT),
                self._where_exact_helps(own)]

    def _versus(self, name: str, own: RunResult, baseline: str, factor: float) -> Target:
        base = self.runs.get(baseline)
        if not _usable(base):
            return Target(name, NA, note=_why(baseline, base))
        return _checked(name, _ratio(own.error, base.error), factor,
                        f"e / e({baseline}) (e({baseline}) = {base.error:.3g})")

    def _where_exact_helps(self, own: RunResult) -> Target:
        name = "where_exact_helps"
        exact, matched = self.runs.get("exact"), self.runs.get("gain_matched")
        if not (_usable(exact) and _usable(matched)):
            missing = "exact" if not _usable(exact) else "gain_matched"
            return Target(name, NA, note=_why(missing, self.runs.get(missing)))
        gain = _ratio(matched.error, exact.error)
        if not gain >= EXACT_GAIN:
            return Target(name, NA, note=f"exact only {gain:.3g}× better than gain_matched")
        return _checked(name, _ratio(own.error, matched.error), 1.0 / LEARNED_GAIN,
                        f"e / e(gain_matched); exact is {gain:.3g}× better")

    def as_dict(self, learned: Iterable[str]) -> dict:
        return {"id": self.case.id, "mode": self.case.mode, "plant": self.case.plant,
                "actuator": self.case.actuator.name, "signal": self.case.signal.name,
                "row": self.case.row, "column": self.case.column,
                "runs": {k: r.as_dict() for k, r in self.runs.items()},
                "targets": {label: [t.as_dict() for t in self.targets(label)]
                            for label in learned if label in self.runs}}


def _no_divergence(own: RunResult) -> Target:
    """Run-away events: divergence, fall-backs to pass-through, the safe state (0 to meet)."""
    safe = not math.isnan(own.safe_state)
    events = own.fallbacks + int(own.diverged) + int(safe)
    what = ([own.note] if own.diverged else []) + (
        [f"{own.fallbacks} fall-back(s)"] if own.fallbacks else []) + (
        [f"safe state at t = {own.safe_state:.2f} s"] if safe else [])
    return _checked("no_divergence", events, 0, "; ".join(what))


def _why(label: str, result: RunResult | None) -> str:
    if result is None:
        return f"{label} not run"
    return f"{label} {result.status}: {result.note}"


def cells_from(cases: Iterable[Case], results: Iterable[RunResult]) -> list[CellResult]:
    """Group run results by case, in the order of ``cases``."""
    by_case: dict[str, dict[str, RunResult]] = {}
    for r in results:
        by_case.setdefault(r.case_id, {})[r.compensator] = r
    return [CellResult(c, by_case.get(c.id, {})) for c in cases]


def missed_targets(cells: Iterable[CellResult], label: str = "drnn",
                   allow_na: bool = False) -> list[tuple[str, Target]]:
    """(cell id, target) of every target ``label`` misses — and, unless ``allow_na``, every
    one that could not be evaluated."""
    return [(cell.case.id, t) for cell in cells for t in cell.targets(label)
            if t.status == MISSED or (t.status == NA and not allow_na
                                      and t.name != "where_exact_helps")]


def assert_targets(cells: Iterable[CellResult], label: str = "drnn",
                   allow_na: bool = False) -> None:
    """AssertionError listing every target ``label`` misses on ``cells`` (see
    :func:`missed_targets`); the acceptance check of issue 12."""
    missed = missed_targets(cells, label, allow_na)
    if missed:
        lines = [f"{cid} {t.name}: {t.value:.3g} > {t.bound:.3g} ({t.miss:.3g}×) {t.note}"
                 if t.status == MISSED else f"{cid} {t.name}: n/a ({t.note})"
                 for cid, t in missed]
        raise AssertionError(f"{label} misses {len(missed)} target(s):\n" + "\n".join(lines))
