"""Reproduce chapter 7 (examples 7.1–7.4, Figs 7.1–7.4) with the in-process simulator.

Each example is its config file, ``config/example_7_x.yaml`` (the tuned settings), built
with :func:`hysteresis_control.build.build_loop` exactly as ``hysteresis-control simulate``
and the ROS nodes build it; every variant is a set of parameter overrides on that file:
the thesis's GNNC gains ("gnnc_thesis"), the file as it is ("gnnc_tuned"), the PID
baseline ("pid"), and the compensator kind (``drnn``, ``duhem_inverse``, ``none``). An
acyclic reference (band-limited random) is run with the tuned file and the DRNN. The
result is a JSON-able dict with the thesis's claimed bound (0.005) and the issue's target
(0.001) beside every measured figure; :func:`plot_chapter7` draws the figures.

The reference is faded in (``reference.fade_in``,
:class:`~hysteresis_control.core.references.FadeIn`) inside the first period, which the
tracking figures exclude.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from ... import build, params
from ...core.metrics import tracking_summary
from ...core.simulator import DivergenceError

__all__ = [
    "EXAMPLES",
    "THESIS_BOUND",
    "TARGET_BOUND",
    "CONTROLLERS",
    "COMPENSATORS",
    "overrides",
    "run_case",
    "run_chapter7",
    "plot_chapter7",
]

#: The thesis's accuracy goal for all four examples, and the issue's target.
THESIS_BOUND = 0.005
TARGET_BOUND = 0.001

_CONFIG = Path(__file__).resolve().parents[3] / "config"
#: Example -> its parameter file (the tuned settings).
EXAMPLES = {
    ex: _CONFIG / f"example_{ex.replace('.', '_')}.yaml" for ex in ("7.1", "7.2", "7.3", "7.4")
}

# The thesis's values of what the tuned files change (chapter 7; λ, γ, ĥ bounds are unstated
# there, so our defaults stand in for them).
_THESIS_2 = {"gnnc.k_a": 50.0, "gnnc.lam": 10.0, "gnnc.gamma": 1.0, "gnnc.h_max": 100.0}
_THESIS_3 = {
    "gnnc.k_d": 220.0,
    "gnnc.region_nodes": (11.0,),
    "gnnc.gamma": 1.0,
    "gnnc.h_max": 100.0,
}
_PID_2 = {
    "controller.kind": "pid",
    "pid.k_p": 2500.0,
    "pid.k_i": 25000.0,
    "pid.k_d": 78.0,
    "pid.derivative_filter": 1e-3,
}
_PID_3 = {
    "controller.kind": "pid",
    "pid.k_p": 4.9,
    "pid.k_i": 1.2,
    "pid.k_d": 4.7,
    "pid.derivative_filter": 1e-3,
}
_VARIANTS = {
    "7.1": (_THESIS_2, _PID_2),
    "7.2": (_THESIS_2, _PID_2),
    "7.3": (_THESIS_3, _PID_3),
    "7.4": (_THESIS_3, _PID_3),
}
CONTROLLERS = ("gnnc_thesis", "gnnc_tuned", "pid")
COMPENSATORS = ("drnn", "duhem_inverse", "none")
#: The acyclic case: no period, so the network cannot learn the hysteresis as a function of
#: the state.
ACYCLIC = {"reference.kind": "band_limited_random", "reference.bandwidth": 1.0}


def overrides(example: str, controller: str = "gnnc_tuned", compensator: str = "drnn") -> dict:
    """The parameter overrides that turn the example's file into this variant."""
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; choose one of {CONTROLLERS}")
    if compensator not in COMPENSATORS:
        raise ValueError(f"unknown compensator {compensator!r}; choose one of {COMPENSATORS}")
    thesis, pid = _VARIANTS[example]
    out = {"gnnc_thesis": thesis, "gnnc_tuned": {}, "pid": pid}[controller]
    return {**out, "compensator.kind": compensator}


def _parameters(example: str, changes: dict) -> dict:
    p = params.node_parameters(EXAMPLES[example])
    for name, value in changes.items():
        nodes = [node for node in p if name in p[node]]
        if not nodes:
            raise ValueError(f"unknown parameter {name!r}")
        for node in nodes:
            p[node] = params.validate(node, {**p[node], name: value})
    return p


def run_case(
    example: str,
    controller: str = "gnnc_tuned",
    compensator: str = "drnn",
    reference: dict | None = None,
    periods: float = 3.0,
    keep_trajectory: bool = False,
) -> dict:
    """One closed-loop run of example 7.x's config file with a variant's overrides.

    ``reference`` overrides the reference parameters (e.g. :data:`ACYCLIC`). Returns the
    metrics of :func:`~hysteresis_control.core.metrics.tracking_summary` (after the first
    period; 2π s for a reference without one), ``diverged_at`` (s, or None) and, with
    ``keep_trajectory``, the Trajectory.
    """
    changes = {**overrides(example, controller, compensator), **(reference or {})}
    p = _parameters(example, changes)
    loop = build.build_loop(p)
    period = loop.reference.period or 2.0 * math.pi
    diverged_at = None
    try:
        traj = loop.run(duration=periods * period)
    except DivergenceError as err:
        traj, diverged_at = err.trajectory, err.step * loop.ts
    out = {
        "example": example,
        "controller": controller,
        "compensator": compensator,
        "reference": p["gnnc_controller"]["reference.kind"],
        "settle_time": period,
        **tracking_summary(traj, settle_time=period, residual_window=period),
        "fallbacks": getattr(loop.compensator, "fallbacks", 0),
        "diverged_at": diverged_at,
        "thesis_bound": THESIS_BOUND,
        "target_bound": TARGET_BOUND,
    }
    if diverged_at is not None:
        out["tracking_max"] = out["tracking_rms"] = math.inf
    out["meets_target"] = bool(out["tracking_max"] <= TARGET_BOUND)
    if keep_trajectory:
        out["trajectory"] = traj
    return out


def run_chapter7(
    examples: Sequence[str] = tuple(EXAMPLES),
    periods: float = 3.0,
    compensators: Sequence[str] = COMPENSATORS,
    controllers: Sequence[str] = CONTROLLERS,
    acyclic: bool = True,
    keep_trajectories: bool = False,
) -> dict:
    """All runs of chapter 7 as a JSON-able dict (trajectories only if asked for).

    ``runs`` lists one summary per (example, controller, compensator); ``acyclic`` adds
    the tuned file + DRNN on :data:`ACYCLIC` per example; ``ratios_none_over_drnn`` gives,
    per example and controller, no-compensator max error / DRNN max error (the issue asks
    for >= 10).
    """
    runs = []
    for ex in examples:
        for ctrl in controllers:
            for comp in compensators:
                runs.append(
                    run_case(ex, ctrl, comp, periods=periods, keep_trajectory=keep_trajectories)
                )
        if acyclic:
            runs.append(
                run_case(
                    ex,
                    "gnnc_tuned",
                    "drnn",
                    reference=ACYCLIC,
                    periods=periods,
                    keep_trajectory=keep_trajectories,
                )
            )
    ratios = {}
    for r in runs:
        if r["compensator"] == "drnn" and r["reference"] != ACYCLIC["reference.kind"]:
            base = [
                b
                for b in runs
                if b["example"] == r["example"]
                and b["controller"] == r["controller"]
                and b["compensator"] == "none"
                and b["reference"] == r["reference"]
            ]
            if base:
                ratios[f"{r['example']}/{r['controller']}"] = (
                    base[0]["tracking_max"] / r["tracking_max"]
                )
    return {
        "thesis_bound": THESIS_BOUND,
        "target_bound": TARGET_BOUND,
        "runs": runs,
        "ratios_none_over_drnn": ratios,
    }


def plot_chapter7(runs: Sequence[dict], outdir: str | Path) -> list[Path]:
    """Figs 7.1–7.4 style PNGs (Agg) for runs made with ``keep_trajectory``.

    Panels: (a) x_d & y, (b) y − x_d.
    """
    from .figures import pyplot

    plt = pyplot()

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    for r in runs:
        traj = r.get("trajectory")
        if traj is None:
            continue
        fig, (ax_a, ax_b) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        ax_a.plot(traj["t"], traj["reference"], label="reference $x_d$")
        ax_a.plot(traj["t"], traj["y"], "--", label="output $x$")
        ax_a.set_ylabel("(a) input & output")
        ax_a.legend(loc="upper right")
        ax_b.plot(traj["t"], traj["tracking_error"])
        for bound, style in ((THESIS_BOUND, ":"), (TARGET_BOUND, "-.")):
            ax_b.axhline(bound, ls=style, color="gray")
            ax_b.axhline(-bound, ls=style, color="gray")
        ax_b.set_ylim(-4 * THESIS_BOUND, 4 * THESIS_BOUND)
        ax_b.set_ylabel("(b) tracking error $x - x_d$")
        ax_b.set_xlabel("t [s]")
        fig.suptitle(
            f"Example {r['example']}: {r['controller']} + {r['compensator']} "
            f"({r['reference']}), max after 1st period {r['tracking_max']:.2e}"
        )
        name = f"fig7_{r['example']}_{r['controller']}_{r['compensator']}_{r['reference']}.png"
        path = outdir / name.replace(".", "_", 1)
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths
