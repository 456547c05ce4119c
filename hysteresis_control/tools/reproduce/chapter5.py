"""Chapter 5 reproduction: on-line hysteresis inverse learning without identifier (figs 5.4–5.11).

w(k) = A sin(k ts) or A[0.6 sin(k ts) + 0.6 sin(k ts/3)], ts = 1 ms, A = 1..4, v(0) = 0, Duhem
actuator with the thesis's parameters, in the loop order of section 6.4 (docs/design.md, "One
step of the loop"): u = comp.step(w), v = H(u), comp.learn(v). Residual = max |w − v| over
the last reference period as % of the range of v there (target <= 0.5 %). Methods: the thesis
rule (5.33/5.34), our normalised rule, the exact model inverse (upper bound) and no
compensator (u = w). The thesis gives no numbers for chapter 5 ("small and bounded"), only
figures.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ...core.drnn_compensator import DRNNCompensator
from ...core.hysteresis import DuhemHysteresis
from ...core.inverse import DuhemInverse, PassThrough
from ...core.references import Sine, SumOfSines

__all__ = ["TARGET_PERCENT", "METHODS", "make_compensator", "make_signal", "run_compensation",
           "run_residual_table", "run_divergence_check", "plot_chapter5"]

TARGET_PERCENT = 0.5
DUHEM = dict(alpha=1.0, c=3.1635, b1=0.345)
METHODS = ("thesis", "normalised", "inverse", "none")
THESIS_CLAIM = "residual 'small and bounded' (no value given)"


def make_compensator(method: str):
    if method == "thesis":
        return DRNNCompensator(learning_rule="thesis")
    if method == "normalised":
        return DRNNCompensator(learning_rule="normalised")
    if method == "inverse":
        return DuhemInverse(**DUHEM)
    if method == "none":
        return PassThrough()
    raise ValueError(f"method must be one of {METHODS}, got {method!r}")


def make_signal(signal: str, amplitude: float):
    if signal == "sine":
        return Sine(amplitude=amplitude)
    if signal == "sum_of_sines":
        return SumOfSines(amplitude=amplitude, weights=(0.6, 0.6), omegas=(1.0, 1.0 / 3.0))
    raise ValueError(f"signal must be 'sine' or 'sum_of_sines', got {signal!r}")


def run_compensation(amplitude: float, signal: str = "sine", method: str = "normalised",
                     periods: float = 2.0, ts: float = 1e-3, record: bool = False,
                     decimate: int = 10) -> dict:
    """One closed-loop compensation run; JSON-able dict (traces only if ``record``)."""
    ref = make_signal(signal, amplitude)
    n = int(round(periods * ref.period / ts))
    t = np.arange(1, n + 1) * ts
    w = ref.value(t)
    comp = make_compensator(method)
    act = DuhemHysteresis(**DUHEM)
    u = np.empty(n)
    v = np.empty(n)
    max_wn = 0.0
    t0 = time.perf_counter()
    for i in range(n):
        u[i] = comp.step(w[i])
        v[i] = act.step(u[i])
        comp.learn(v[i])
        if method in ("thesis", "normalised") and i % 100 == 0:
            max_wn = max(max_wn, comp.net.weight_norm())
    elapsed = time.perf_counter() - t0
    last = slice(n - int(round(ref.period / ts)), n)
    finite = bool(np.all(np.isfinite(v)) and np.all(np.isfinite(u)))
    span = float(v[last].max() - v[last].min()) if finite else math.nan
    res = float(np.max(np.abs(w[last] - v[last]))) if finite else math.nan
    diag = comp.diagnostics()
    out = {"amplitude": amplitude, "signal": signal, "method": method, "periods": periods,
           "steps": n, "finite": finite, "output_range": span, "max_residual": res,
           "residual_percent": 100.0 * res / span if finite and span > 0 else math.nan,
           "max_weight_norm": max_wn if method in ("thesis", "normalised") else None,
           "diverged_flag": bool(diag.get("diverged", False)),
           "us_per_step_loop": 1e6 * elapsed / n}
    out["meets_target"] = bool(out["residual_percent"] <= TARGET_PERCENT)
    if record:
        sl = slice(None, None, decimate)
        out["traces"] = {"t": t[sl].tolist(), "w": w[sl].tolist(), "u": u[sl].tolist(),
                         "v": v[sl].tolist()}
    return out


def run_residual_table(amplitudes=(1, 2, 3, 4), signals=("sine", "sum_of_sines"), methods=METHODS,
                       periods: float = 2.0, record: bool = False) -> dict:
    """Residual table: thesis rule vs ours, with the exact inverse and no compensator."""
    rows = [run_compensation(float(a), s, m, periods=periods, record=record)
            for s in signals for a in amplitudes for m in methods]
    return {"table": "chapter5_residual", "target_percent": TARGET_PERCENT, "periods": periods,
            "thesis_claim": THESIS_CLAIM,
            "metric": "max |w - v| over the last reference period, % of the range of v",
            "rows": rows,
            "passes": {m: all(r["meets_target"] for r in rows if r["method"] == m)
                       for m in methods}}


def run_divergence_check(
    amplitudes=(5, 6, 7, 8),
    signals=("sine", "sum_of_sines"),
    methods=("thesis", "normalised"),
    periods: float = 1.0,
) -> dict:
    """No NaN and bounded weights for A up to 8."""
    rows = [
        run_compensation(float(a), s, m, periods=periods)
        for s in signals
        for a in amplitudes
        for m in methods
    ]
    ok = {
        m: all(
            r["finite"] and r["max_weight_norm"] is not None and r["max_weight_norm"] < 100.0
            for r in rows
            if r["method"] == m
        )
        for m in methods
    }
    return {"check": "divergence", "rows": rows, "bounded_and_finite": ok}


def plot_chapter5(results: dict | None, outdir, amplitudes=None) -> list[Path]:
    """Figures like 5.4–5.11 — per signal, A and learning rule: (a) w & v, (b) u, (c) learning
    error w − v, (d) hysteresis v–u and its inverse u–w, (e) compensation effect v vs w.
    ``results`` from ``run_residual_table(record=True)``, or None to run it."""
    from .figures import pyplot

    plt = pyplot()

    if results is None or not any("traces" in r for r in results["rows"]):
        results = run_residual_table(
            record=True,
            methods=("thesis", "normalised"),
            periods=results["periods"] if results else 2.0,
        )
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    for r in results["rows"]:
        if "traces" not in r or r["method"] not in ("thesis", "normalised", "inverse"):
            continue
        if amplitudes is not None and r["amplitude"] not in amplitudes:
            continue
        tr = {k: np.asarray(x) for k, x in r["traces"].items()}
        fig, ax = plt.subplots(2, 3, figsize=(13, 6.5))
        ax = ax.ravel()
        ax[0].plot(tr["t"], tr["w"], label="w")
        ax[0].plot(tr["t"], tr["v"], "--", label="v")
        ax[0].set_title("(a) input & output")
        ax[0].legend(fontsize=7)
        ax[1].plot(tr["t"], tr["u"])
        ax[1].set_title("(b) control input u")
        ax[2].plot(tr["t"], tr["w"] - tr["v"], lw=0.8)
        ax[2].set_title("(c) learning error w − v")
        ax[3].plot(tr["u"], tr["v"], label="hysteresis v(u)")
        ax[3].plot(tr["w"], tr["u"], label="inverse u(w)")
        ax[3].set_title("(d) hysteresis & its inverse")
        ax[3].legend(fontsize=7)
        ax[4].plot(tr["w"], tr["v"])
        ax[4].set_xlabel("w")
        ax[4].set_ylabel("v")
        ax[4].set_title("(e) compensation effect")
        ax[5].axis("off")
        ax[5].text(
            0.0,
            0.5,
            f"residual {r['residual_percent']:.4f} % of range\n"
            f"target {TARGET_PERCENT} %\nmax weight {r['max_weight_norm']}",
            fontsize=10,
            va="center",
        )
        for a in (ax[0], ax[1], ax[2]):
            a.set_xlabel("t [s]")
        fig.suptitle(f"Chapter 5 — {r['method']} ({r['signal']}, A = {r['amplitude']:g})")
        fig.tight_layout()
        p = outdir / f"chapter5_{r['signal']}_A{r['amplitude']:g}_{r['method']}.png"
        fig.savefig(p, dpi=80)
        plt.close(fig)
        paths.append(p)
    return paths
