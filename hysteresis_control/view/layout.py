"""The Foxglove layout shipped with the package, and the topics its panels read.

``config/foxglove/loop_layout.json`` is a layout as Foxglove exports it (Layouts → Import
from file): ``configById`` holds each panel's settings, ``layout`` arranges them. Its
panels name topics in message paths (``/v.data``) and, for diagnostics panels, in
``topicToRender``; :func:`topic_references` collects them so a test can hold them against
what a bag and the live view carry.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hysteresis_control.params import config_dir

__all__ = ["LAYOUT_FILE", "layout_path", "load_layout", "panel_ids", "topic_references"]

LAYOUT_FILE = Path("foxglove") / "loop_layout.json"
"""Where the layout lies in the package's config folder."""
_TOPIC_KEYS = ("value", "topicToRender")   # message paths (plots) and topics (diagnostics)


def layout_path() -> Path:
    """The shipped layout file (source tree, installed share, or beside the package).

    Returns
    -------
    Path
        Path of ``loop_layout.json``.
    """
    return config_dir() / LAYOUT_FILE


def load_layout(path: Path | None = None) -> dict[str, Any]:
    """The layout as a dict.

    Parameters
    ----------
    path : Path, optional
        Layout file (default: :func:`layout_path`).

    Returns
    -------
    dict
        The parsed JSON.
    """
    return json.loads((path or layout_path()).read_text())


def panel_ids(node: str | dict[str, Any]) -> Iterator[str]:
    """The panel ids a ``layout`` tree arranges, left to right.

    Parameters
    ----------
    node : str or dict
        A panel id, or a split (``first``, ``second``).

    Yields
    ------
    str
        Panel ids.
    """
    if isinstance(node, str):
        yield node
    else:
        yield from panel_ids(node["first"])
        yield from panel_ids(node["second"])


def topic_references(layout: dict[str, Any]) -> dict[str, set[str]]:
    """Every topic the layout's panels read, with the message fields they read of it.

    Parameters
    ----------
    layout : dict
        From :func:`load_layout`.

    Returns
    -------
    dict of str to set of str
        Topic name (``/v``) → fields (``{"data"}``; empty for a whole-message panel).
    """
    references: dict[str, set[str]] = {}
    for value in _strings(layout["configById"]):
        topic, _, field = value.partition(".")
        references.setdefault(topic, set()).update([field] if field else [])
    return references


def _strings(tree: Any) -> Iterator[str]:
    """The values of every :data:`_TOPIC_KEYS` key in a JSON tree."""
    if isinstance(tree, dict):
        for key, value in tree.items():
            if key in _TOPIC_KEYS and isinstance(value, str):
                yield value
            else:
                yield from _strings(value)
    elif isinstance(tree, list):
        for item in tree:
            yield from _strings(item)
