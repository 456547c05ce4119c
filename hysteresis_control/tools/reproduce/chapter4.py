"""Chapter 4: on-line hysteresis identification with the DRNNI (Table 4.1, figs 4.3–4.20).

u(k) = A sin(k ts), ts = 1 ms, Duhem actuator (α = 1, c = 3.1635, B1 = 0.345, v(0) = 0).
The error is the a-priori learning error e_m(k) = v(k) − y_m(k) (y_m computed before learning
from v(k)); "max error" is max |e_m| over the last input period as % of the range of v there.

Configurations per variant:

* ``thesis`` — the thesis's rate: (4.24) for the adaptive variant, (4.22) for the fixed one, with
  Θ = max(1, max|u|, max|v|) as Theorem 4.1 requires, and equal fixed input weights 1/Θ (4.39);
* ``normalised`` — η_k = μ/(ε + ‖∂O/∂W‖²) (4.13 scaled), μ = 1.6, same Θ and weights.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...core.drnn import NORMALISED_MU, DRNNIdentifier
from ...core.hysteresis import DuhemHysteresis

__all__ = [
    "THESIS_TABLE_4_1",
    "TARGET_PERCENT",
    "run_identification",
    "run_table_4_1",
    "plot_chapter4",
]

#: Table 4.1: max learning error (% of output range) per amplitude.
THESIS_TABLE_4_1 = {
    "adaptive": {1: 0.11, 2: 0.16, 3: 0.2, 4: 0.65},
    "fixed": {1: 0.11, 2: 0.15, 3: 0.17, 4: 0.18},
}
TARGET_PERCENT = 0.05
DUHEM = dict(alpha=1.0, c=3.1635, b1=0.345)


def run_identification(
    amplitude: float,
    variant: str = "fixed",
    config: str = "thesis",
    periods: float = 3.0,
    ts: float = 1e-3,
    mu: float = NORMALISED_MU,
    record: bool = False,
    decimate: int = 10,
) -> dict:
    """One identification run; returns a JSON-able dict (traces only if ``record``)."""
    period = 2.0 * math.pi
    n = int(round(periods * period / ts))
    k = np.arange(1, n + 1)
    u = amplitude * np.sin(k * ts)
    v = DuhemHysteresis(**DUHEM).run(u)
    if config not in ("thesis", "normalised"):
        raise ValueError(f"config must be 'thesis' or 'normalised', got {config!r}")
    idf = DRNNIdentifier.for_data(u, v, variant, learning_rate=config, mu=mu)
    theta = idf.theta
    y = np.empty(n)
    e = np.empty(n)
    for i in range(n):
        y[i] = idf.predict(u[i])
        e[i] = idf.learn(v[i])
    last = slice(n - int(round(period / ts)), n)
    span = float(v[last].max() - v[last].min())
    finite = bool(np.all(np.isfinite(e)))
    max_err = float(np.max(np.abs(e[last]))) if finite else math.nan
    out = {
        "amplitude": amplitude,
        "variant": variant,
        "config": config,
        "theta": theta,
        "eta": idf.eta if config == "thesis" else None,
        "mu": mu if config == "normalised" else None,
        "steps": n,
        "output_range": span,
        "max_error": max_err,
        "max_error_percent": 100.0 * max_err / span if finite and span > 0 else math.nan,
        "finite": finite,
    }
    if record:
        sl = slice(None, None, decimate)
        out["traces"] = {
            "t": (k[sl] * ts).tolist(),
            "u": u[sl].tolist(),
            "v": v[sl].tolist(),
            "y_m": y[sl].tolist(),
            "e_m": e[sl].tolist(),
        }
    return out


def run_table_4_1(
    amplitudes=(1, 2, 3, 4),
    periods: float = 3.0,
    configs=("thesis", "normalised"),
    record: bool = False,
) -> dict:
    """Table 4.1 with the thesis's values side by side; ``passes`` checks the 0.05 % target."""
    rows = []
    for a in amplitudes:
        for variant in ("adaptive", "fixed"):
            for cfg in configs:
                r = run_identification(float(a), variant, cfg, periods=periods, record=record)
                r["thesis_percent"] = THESIS_TABLE_4_1[variant].get(int(a))
                r["meets_target"] = bool(r["max_error_percent"] <= TARGET_PERCENT)
                rows.append(r)
    return {
        "table": "4.1",
        "target_percent": TARGET_PERCENT,
        "periods": periods,
        "metric": "max |v - y_m| over the last period, % of the range of v",
        "rows": rows,
        "passes": {
            cfg: all(r["meets_target"] for r in rows if r["config"] == cfg) for cfg in configs
        },
    }


def plot_chapter4(results: dict | None, outdir) -> list[Path]:
    """Figures like 4.3–4.20: per variant and config, rows A, columns (loop v–u true & learned,
    learning error). ``results`` from ``run_table_4_1(record=True)``, or None to run it."""
    from .figures import pyplot

    plt = pyplot()
    if results is None or not any("traces" in r for r in results["rows"]):
        results = run_table_4_1(record=True, periods=results["periods"] if results else 3.0)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    groups = {}
    for r in results["rows"]:
        groups.setdefault((r["variant"], r["config"]), []).append(r)
    for (variant, cfg), rows in groups.items():
        fig, axes = plt.subplots(len(rows), 2, figsize=(10, 2.6 * len(rows)), squeeze=False)
        for ax, r in zip(axes, rows):
            tr = r["traces"]
            ax[0].plot(tr["u"], tr["v"], lw=1.5, label="hysteresis (4.2)")
            ax[0].plot(tr["u"], tr["y_m"], "--", lw=1, label="DRNNI y_m")
            ax[0].set_xlabel("u")
            ax[0].set_ylabel("v")
            ax[0].set_title(f"A = {r['amplitude']:g}: loop, learned vs true")
            ax[0].legend(fontsize=7)
            ax[1].plot(tr["t"], tr["e_m"], lw=0.8)
            ax[1].set_xlabel("t [s]")
            ax[1].set_ylabel("e_m = v − y_m")
            ax[1].set_title(f"max {r['max_error_percent']:.3f} % (thesis {r['thesis_percent']} %)")
        fig.suptitle(f"Chapter 4 — DRNNI {variant} weights, {cfg} rate")
        fig.tight_layout()
        p = outdir / f"chapter4_{variant}_{cfg}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)
    # Table 4.1 as a bar chart
    fig, ax = plt.subplots(figsize=(7, 3.5))
    labels, vals, thesis = [], [], []
    for r in results["rows"]:
        labels.append(f"{r['variant'][0]}/{r['config'][:4]} A{r['amplitude']:g}")
        vals.append(r["max_error_percent"])
        thesis.append(r["thesis_percent"] or np.nan)
    x = np.arange(len(labels))
    ax.bar(x - 0.2, vals, 0.4, label="measured")
    ax.bar(x + 0.2, thesis, 0.4, label="thesis Table 4.1")
    ax.axhline(TARGET_PERCENT, color="k", ls=":", label="target 0.05 %")
    ax.set_yscale("log")
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=70, fontsize=7)
    ax.set_ylabel("max error [% of range]")
    ax.legend(fontsize=7)
    fig.tight_layout()
    p = outdir / "chapter4_table_4_1.png"
    fig.savefig(p, dpi=90)
    plt.close(fig)
    paths.append(p)
    return paths
