"""Checkpoints of learned weights (DRNN, GNNC): atomic, checksummed JSON files.

A component's ``state_dict()`` (nested dicts, lists, numbers, numpy arrays) is written
as JSON — float64 values survive exactly, since JSON numbers are written with
``repr``; NaN marks an empty history slot and is kept — with a SHA-256 of its
canonical text. Whether the weights are usable (finite, within their bounds) is
checked by the component's own ``load_state_dict``. A restarted node warm-starts from
where it was; a damaged or foreign file is refused with a clear error instead.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["CheckpointError", "save_checkpoint", "load_checkpoint"]

_FORMAT = "hysteresis_control-checkpoint-1"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used; the message names the file and the reason."""


def _plain(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def _canonical(kind: str, state: Any) -> str:
    return json.dumps({"kind": kind, "state": state}, sort_keys=True)


def save_checkpoint(path: str | Path, kind: str, state: Mapping[str, Any]) -> Path:
    """Write ``state`` (a component's ``state_dict()``) for a component of ``kind``.

    The file is written beside its destination and renamed over it, so a crash mid-write
    leaves the previous checkpoint intact.
    """
    path = Path(path)
    plain = _plain(state)
    text = _canonical(kind, plain)
    doc = {"format": _FORMAT, "kind": kind, "sha256": hashlib.sha256(text.encode()).hexdigest(),
           "state": plain}
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(doc, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(path: str | Path, kind: str) -> dict[str, Any]:
    """Read a checkpoint written by :func:`save_checkpoint` for ``kind``; raise CheckpointError."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint {path}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"checkpoint {path}: not a readable checkpoint ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT:
        raise CheckpointError(f"checkpoint {path}: not a hysteresis_control checkpoint")
    if doc.get("kind") != kind:
        raise CheckpointError(
            f"checkpoint {path}: holds a '{doc.get('kind')}' state, expected '{kind}'"
        )
    text = _canonical(kind, doc.get("state"))
    if doc.get("sha256") != hashlib.sha256(text.encode()).hexdigest():
        raise CheckpointError(f"checkpoint {path}: checksum mismatch (file damaged or edited)")
    return doc["state"]
