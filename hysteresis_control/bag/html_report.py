"""``inspect --html DIR``: one self-contained HTML page of a bag's report.

The page holds :func:`~hysteresis_control.bag.inspect.inspect_bag`'s figures (PNG, embedded
as data URIs) and its summary: the run, the topics table and the loop metrics, so it can be
mailed or archived alone; it loads nothing from anywhere.
"""

from __future__ import annotations

import base64
import html
import tempfile
from pathlib import Path
from typing import Any

from .inspect import format_report, inspect_bag

__all__ = ["PAGE_NAME", "render_page", "write_html_report"]

PAGE_NAME = "report.html"
_STYLE = """body{font-family:sans-serif;margin:2em;max-width:70em}
table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .6em;text-align:right}
th:first-child,td:first-child{text-align:left}figure{margin:1em 0}img{max-width:100%}"""
_COLUMNS = (("type", "type"), ("count", "count"), ("rate_hz", "rate Hz"), ("gaps", "gaps"),
            ("max_gap_s", "max gap s"))


def _cell(value: Any) -> str:
    text = "-" if value is None else f"{value:.6g}" if isinstance(value, float) else str(value)
    return f"<td>{html.escape(text)}</td>"


def render_page(report: dict[str, Any], figures: dict[str, bytes]) -> str:
    """The HTML page of a report.

    Parameters
    ----------
    report : dict
        From :func:`~hysteresis_control.bag.inspect.inspect_bag`.
    figures : dict of str to bytes
        Figure name → PNG bytes, in page order.

    Returns
    -------
    str
        A complete HTML document.
    """
    summary = report["summary"]
    rows = "".join(f"<tr><td>{html.escape(name)}</td>"
                   f"{''.join(_cell(t.get(key)) for key, _ in _COLUMNS)}</tr>"
                   for name, t in summary["topics"].items())
    head = "".join(f"<th>{label}</th>" for _, label in _COLUMNS)
    images = "".join(
        f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,'
        f'{base64.b64encode(png).decode()}"><figcaption>{html.escape(name)}</figcaption></figure>'
        for name, png in figures.items())
    title = html.escape(Path(summary["path"]).name)
    return (f"<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>{title}</title>"
            f"<style>{_STYLE}</style></head><body><h1>{title}</h1>"
            f"<h2>Summary</h2><pre>{html.escape(format_report(report))}</pre>"
            f"<h2>Topics</h2><table><tr><th>topic</th>{head}</tr>{rows}</table>"
            f"<h2>Figures</h2>{images or '<p>no figure: the bag lacks their topics</p>'}"
            f"</body></html>\n")


def write_html_report(bag: str | Path, out_dir: Path, settle: float | None = None) -> Path:
    """Write the page of a bag into ``out_dir`` (created).

    Parameters
    ----------
    bag : str or Path
        Bag directory or ``.mcap`` file.
    out_dir : Path
        Folder of the page.
    settle : float, optional
        As for :func:`~hysteresis_control.bag.inspect.inspect_bag`.

    Returns
    -------
    Path
        The page, ``out_dir/report.html``.

    Raises
    ------
    BagError
        Not a usable bag.
    """
    with tempfile.TemporaryDirectory() as tmp:
        report = inspect_bag(bag, settle=settle, plot_dir=Path(tmp))
        figures = {name: Path(where).read_bytes() for name, where in report.pop("plots").items()
                   if not where.startswith("skipped")}
    out_dir.mkdir(parents=True, exist_ok=True)
    page = out_dir / PAGE_NAME
    page.write_text(render_page(report, figures))
    return page
