"""PNG figures of a recorded run (matplotlib, Agg backend, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - the backend must be chosen first
import numpy as np  # noqa: E402

from .msgtypes import TYPESTORE  # noqa: E402
from .reader import BagContents, TopicData  # noqa: E402


def _by_name(bag: BagContents) -> dict[str, np.ndarray]:
    """Float64 topics by their last name component (``/ns/y`` → ``y``)."""
    return {t.base_name: t.values for t in bag.topics.values()
            if t.values is not None and t.count}


def _pair(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two signals cut to a common length (paired by sample index)."""
    n = min(len(a), len(b))
    return a[:n], b[:n]


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _weights(topic: TopicData) -> np.ndarray:
    """Rows of learned weights: Float64 values, or the ``data`` of array messages."""
    if topic.values is not None:
        return topic.values[:, None]
    rows = [np.asarray(TYPESTORE.deserialize_cdr(raw, topic.msgtype).data, dtype=float)
            for raw in topic.raw or []]
    width = min((len(r) for r in rows), default=0)
    return np.array([r[:width] for r in rows]) if width else np.empty((0, 0))


def write_plots(bag: BagContents, out_dir: Path, ts: float) -> dict[str, str]:
    """Draw the run's figures that its topics allow.

    Parameters
    ----------
    bag : BagContents
        The bag.
    out_dir : Path
        Folder for the PNGs (created).
    ts : float
        Sample time; the x axis is step × ts.

    Returns
    -------
    dict of str to str
        Figure name → PNG path, or → ``"skipped: <reason>"``.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    s = _by_name(bag)
    figures: dict[str, str] = {}
    if "reference" in s and "y" in s:
        ref, y = _pair(s["reference"], s["y"])
        t = np.arange(len(y)) * ts
        fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
        top.plot(t, ref, label="reference $x_d$")
        top.plot(t, y, label="output $y$", linewidth=0.8)
        top.set_ylabel("position")
        top.legend(loc="upper right")
        error = s.get("tracking_error", y - ref)
        bottom.plot(np.arange(len(error)) * ts, error, color="C3", linewidth=0.8,
                    label="tracking error")
        if "compensation_error" in s:
            ce = s["compensation_error"]
            bottom.plot(np.arange(len(ce)) * ts, ce, color="C2", linewidth=0.8,
                        label="compensation error $w-v$")
        bottom.set_xlabel("time [s]")
        bottom.set_ylabel("error")
        bottom.legend(loc="upper right")
        figures["tracking"] = str(_save(fig, out_dir / "tracking.png"))
    else:
        figures["tracking"] = "skipped: needs topics reference and y"
    for name, x_name, title in (("hysteresis_loop", "u", "actuator: v vs u"),
                                ("compensated_loop", "w", "compensated: v vs w")):
        if x_name in s and "v" in s:
            x, v = _pair(s[x_name], s["v"])
            fig, ax = plt.subplots(figsize=(6, 6))
            ax.plot(x, v, linewidth=0.6)
            if x_name == "w":
                lo, hi = float(np.min(x)), float(np.max(x))
                ax.plot([lo, hi], [lo, hi], "k--", linewidth=0.8, label="ideal v = w")
                ax.legend(loc="upper left")
            ax.set_xlabel(x_name)
            ax.set_ylabel("v")
            ax.set_title(title)
            figures[name] = str(_save(fig, out_dir / f"{name}.png"))
        else:
            figures[name] = f"skipped: needs topics {x_name} and v"
    weight_topics = [t for t in bag.topics.values() if "weight" in t.base_name and t.count]
    if weight_topics:
        fig, ax = plt.subplots(figsize=(9, 4))
        for topic in weight_topics:
            rows = _weights(topic)
            times = (topic.log_time_ns[: len(rows)] - topic.log_time_ns[0]) * 1e-9
            for i in range(rows.shape[1]):
                label = f"{topic.name}[{i}]" if rows.shape[1] <= 10 else None
                ax.plot(times, rows[:, i], linewidth=0.7, label=label)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("weight")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize="small")
        figures["weights"] = str(_save(fig, out_dir / "weights.png"))
    else:
        figures["weights"] = "skipped: no topic named *weight*"
    return figures
