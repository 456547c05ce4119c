"""``hysteresis-control reproduce``: the thesis's results, regenerated and set beside its claims.

Runs chapter 4 (Table 4.1: DRNN identification), chapter 5 (inverse-compensation
residuals, thesis learning rule against ours, and the A <= 8 divergence check) and
chapter 7 (examples 7.1–7.4 and the baselines), then writes into one folder:
``report.json`` (every figure), ``report.md`` (the tables) and the PNG figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

__all__ = ["add_arguments", "run", "markdown_table"]

CHAPTERS = ("4", "5", "7")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: reports/reproduce_<date>_<time>)")
    parser.add_argument("--chapters", default=",".join(CHAPTERS),
                        help="comma-separated subset of 4,5,7 (default: all)")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="fewer periods per run (a minute instead of several; figures less converged)",
    )
    parser.add_argument("--no-plots", dest="plots", action="store_false", help="tables only")


def markdown_table(rows: Iterable[dict], columns: list[tuple[str, str]]) -> str:
    """A Markdown table of ``rows`` with (key, header) ``columns``; floats to 4 digits."""

    def cell(v: Any) -> str:
        if isinstance(v, bool):
            return "yes" if v else "**no**"
        if isinstance(v, float):
            return f"{v:.4g}"
        return "" if v is None else str(v)

    lines = ["| " + " | ".join(h for _, h in columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(r.get(k)) for k, _ in columns) + " |" for r in rows]
    return "\n".join(lines)


def _chapter4(quick: bool, plots: bool, out: Path) -> tuple[dict, str]:
    from hysteresis_control.tools.reproduce import chapter4

    result = chapter4.run_table_4_1(periods=2.0 if quick else 3.0)
    md = [
        "## Table 4.1 — DRNN identification "
        "(max |v − y_m| over the last period, % of the range of v)",
        f"Target ≤ {result['target_percent']} %; thesis 0.11–0.65 %.",
        "",
        markdown_table(
            result["rows"],
            [
                ("amplitude", "A"),
                ("variant", "variant"),
                ("config", "learning rate"),
                ("max_error_percent", "ours %"),
                ("thesis_percent", "thesis %"),
                ("meets_target", "≤ target"),
            ],
        ),
    ]
    if plots:
        result["figures"] = [str(p) for p in chapter4.plot_chapter4(None, out)]
    return result, "\n".join(md)


def _chapter5(quick: bool, plots: bool, out: Path) -> tuple[dict, str]:
    from hysteresis_control.tools.reproduce import chapter5

    table = chapter5.run_residual_table(periods=1.0 if quick else 2.0)
    diverge = chapter5.run_divergence_check()
    cols = [
        ("signal", "signal"),
        ("amplitude", "A"),
        ("method", "compensator"),
        ("residual_percent", "max |w − v| %"),
        ("finite", "finite"),
        ("meets_target", "≤ target"),
    ]
    md = [
        "## Chapter 5 — inverse compensation residual "
        "(max |w − v| over the last period, % of the range of v)",
        f"Target ≤ {table['target_percent']} %; the thesis says only 'small and bounded'. "
        "`thesis` is the learning rate (5.33)/(5.34), `normalised` ours, `inverse` the exact "
        "model inverse, `none` u = w.",
        "",
        markdown_table(table["rows"], cols),
        "",
        "### Divergence check, A = 5–8",
        "",
        markdown_table(
            diverge["rows"],
            cols[:3]
            + [
                ("residual_percent", "max |w − v| %"),
                ("max_weight_norm", "max ‖W‖"),
                ("finite", "finite"),
            ],
        ),
    ]
    result = {"residuals": table, "divergence": diverge}
    if plots:
        result["figures"] = [str(p) for p in chapter5.plot_chapter5(None, out)]
    return result, "\n".join(md)


def _chapter7(quick: bool, plots: bool, out: Path) -> tuple[dict, str]:
    from hysteresis_control.tools.reproduce import chapter7

    result = chapter7.run_chapter7(periods=2.0 if quick else 3.0, keep_trajectories=plots)
    runs = result.get("runs", [])
    if plots:
        result["figures"] = [str(p) for p in chapter7.plot_chapter7(runs, out)]
    for r in runs:
        r.pop("trajectory", None)
    md = [
        "## Chapter 7 — tracking (max |x − x_d| after the first reference period)",
        "Target ≤ 0.001 and ≥ 10× below the no-compensator loop; thesis claims ≤ 0.005.",
        "",
        markdown_table(runs, [(k, k) for k in _columns(runs)]),
    ]
    return result, "\n".join(md)


def _columns(rows: list[dict]) -> list[str]:
    keys: list[str] = []
    for r in rows:
        keys += [k for k, v in r.items() if k not in keys and not isinstance(v, (dict, list))]
    return keys


def run(args: argparse.Namespace) -> int:
    chapters = [c.strip() for c in args.chapters.split(",") if c.strip()]
    unknown = sorted(set(chapters) - set(CHAPTERS))
    if unknown:
        print(
            f"error: unknown chapter(s) {', '.join(unknown)}; choose from 4, 5, 7", file=sys.stderr
        )
        return 2
    out = args.out or Path("reports") / time.strftime("reproduce_%Y%m%d_%H%M%S")
    out.mkdir(parents=True, exist_ok=True)
    runners = {"4": _chapter4, "5": _chapter5, "7": _chapter7}
    report: dict[str, Any] = {}
    sections = ["# hysteresis_control — thesis results reproduced", ""]
    for chapter in chapters:
        start = time.perf_counter()
        print(f"chapter {chapter} …", file=sys.stderr, flush=True)
        result, md = runners[chapter](args.quick, args.plots, out)
        result["wall_time_s"] = time.perf_counter() - start
        report[f"chapter{chapter}"] = result
        sections += [md, ""]
        print(f"chapter {chapter} done in {result['wall_time_s']:.0f} s", file=sys.stderr)
    (out / "report.json").write_text(json.dumps(report, indent=2, default=str))
    (out / "report.md").write_text("\n".join(sections))
    print("\n".join(sections))
    print(f"report written to {out}/ (report.json, report.md, *.png)")
    return 0
