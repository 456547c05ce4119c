"""Running the grid: one (case, compensator) pair per run, in parallel worker processes.

Open loop
    w(t) is the case's signal, built as a reference (faded in over 2 s), sampled at the
    configuration's ts for ``open_duration`` s; ``compensate`` drives the actuator through the
    compensator. Figure: max |w − v| over the last ``open_window`` of the run, as % of the
    range of w over the whole run.
Closed loop
    ``build.build_loop`` of the shipped configuration with the case's one change, the
    compensator replaced by the one under test, run for ``closed_duration`` s. Figure:
    max |x − x_d| for t >= ``closed_settle`` (past the 2-s fade-in and the first period of
    the shipped sin t). The run diverged if |x| left ``divergence_factor`` × max |x_d| (the
    simulator's ``DivergenceError``); the compensator's fall-backs to pass-through (its
    run-away monitor), the loop's safe state (|x − x_d| beyond ``safety.tracking_bound``) and
    the share of steps at an actuator limit are recorded beside.

Every run is deterministic: the references' random seeds are fixed, the networks start from
their fixed initial weights, and nothing else draws random numbers.
"""

from __future__ import annotations

import logging
import math
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .cases import Case
from .compensators import Unavailable, make_compensator

__all__ = ["Settings", "Run", "RunResult", "run_one", "run_all", "runs_for"]


@dataclass(frozen=True)
class Settings:
    """Durations and windows of the figures (module docstring)."""

    open_duration: float = 60.0
    open_window: float = 0.4
    closed_duration: float = 30.0
    closed_settle: float = 10.0
    divergence_factor: float = 100.0

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


@dataclass(frozen=True)
class Run:
    """One compensator on one case."""

    case: Case
    compensator: str


@dataclass(frozen=True)
class RunResult:
    """What one run gave.

    Attributes
    ----------
    case_id, compensator : str
    status : {"ok", "diverged", "unavailable", "error"}
        ``error``: the run raised (``note`` has the exception); ``diverged``: the loop left
        its bound, or (open loop) v went non-finite.
    error : float
        The figure (open: % of the range of w; closed: max |x − x_d|); inf if diverged, NaN
        if unavailable or failed.
    fallbacks : int
        Times the compensator's run-away monitor switched it to pass-through.
    safe_state : float
        Closed loop: when the loop entered its safe state (|x − x_d| beyond the tracking
        bound: adaptation frozen, compensator in pass-through), s; NaN if it never did.
    saturated : float
        Closed loop: share of the steps at which an actuator limit acted.
    note : str
        Why unavailable / where it diverged / the exception.
    log : tuple of str
        What the package logged while building and running (e.g. a lattice resized).
    seconds, cpu_seconds : float
        Wall and CPU time of the run (on a shared machine the CPU time is the one to add up).
    """

    case_id: str
    compensator: str
    status: str
    error: float
    fallbacks: int = 0
    safe_state: float = math.nan
    saturated: float = 0.0
    note: str = ""
    log: tuple[str, ...] = ()
    seconds: float = 0.0
    cpu_seconds: float = 0.0

    @property
    def diverged(self) -> bool:
        return self.status == "diverged"

    @property
    def ran_away(self) -> bool:
        """Diverged, fell back to pass-through, or entered the safe state."""
        return self.diverged or self.fallbacks > 0 or not math.isnan(self.safe_state)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for key in ("error", "safe_state"):
            d[key] = d[key] if math.isfinite(d[key]) else None
        d["log"] = list(self.log)
        return d


def _nodes(case: Case) -> dict[str, dict[str, Any]]:
    """Validated parameters of every node: the case's configuration with its overrides."""
    from hysteresis_control.params import config_dir, node_parameters, validate

    path = config_dir() / f"{case.plant}.yaml" if case.plant else None
    nodes = node_parameters(path)
    nodes["actuator_plant"] = validate("actuator_plant",
                                       {**nodes["actuator_plant"], **case.actuator.params})
    nodes["gnnc_controller"] = validate("gnnc_controller",
                                        {**nodes["gnnc_controller"], **case.signal.params})
    return nodes


def _open(case: Case, label: str, settings: Settings) -> dict[str, Any]:
    from hysteresis_control import build
    from hysteresis_control.core.compensator import compensate

    nodes = _nodes(case)
    actuator = build.build_actuator(nodes["actuator_plant"])
    compensator = make_compensator(label, actuator, nodes)
    ts = nodes["actuator_plant"]["ts"]
    t = np.arange(int(round(settings.open_duration / ts))) * ts
    w = np.asarray(build.build_reference(nodes["gnnc_controller"]).value(t), dtype=float)
    _, v = compensate(compensator, actuator, w)
    fallbacks = int(getattr(compensator, "fallbacks", 0))
    if not np.all(np.isfinite(v)):
        return {"status": "diverged", "error": math.inf, "fallbacks": fallbacks,
                "note": "v went non-finite"}
    tail = t >= (1.0 - settings.open_window) * t[-1]
    error = 100.0 * float(np.max(np.abs(w[tail] - v[tail]))) / float(np.ptp(w))
    return {"status": "ok", "error": error, "fallbacks": fallbacks}


def _closed(case: Case, label: str, settings: Settings) -> dict[str, Any]:
    from hysteresis_control import build
    from hysteresis_control.core.simulator import DivergenceError

    nodes = _nodes(case)
    loop = build.build_loop(nodes)
    loop.compensator = compensator = make_compensator(label, loop.actuator, nodes)
    steps = int(round(settings.closed_duration / loop.ts))
    peak = float(np.max(np.abs(loop.reference.value(np.arange(steps) * loop.ts))))
    loop.divergence_bound = settings.divergence_factor * max(peak, 1e-3)
    try:
        traj = loop.run(steps=steps)
        outcome = {"status": "ok", "error": float(np.max(np.abs(
            traj["tracking_error"][traj["t"] >= settings.closed_settle])))}
    except DivergenceError as exc:
        traj = exc.trajectory
        outcome = {"status": "diverged", "error": math.inf,
                   "note": f"|x| > {exc.bound:.3g} at t = {exc.step * loop.ts:.2f} s"}
    safe = traj.safe_state
    return {**outcome, "fallbacks": int(getattr(compensator, "fallbacks", 0)),
            "saturated": traj.saturated_share,
            "safe_state": math.nan if safe is None else safe.time}


_MODES = {"open": _open, "closed": _closed}


def run_one(run: Run, settings: Settings = Settings()) -> RunResult:
    """Run one compensator on one case; never raises (a failure is a result with a note)."""
    start, cpu = time.perf_counter(), time.process_time()
    logged = _Collector()
    logger = logging.getLogger("hysteresis_control")
    logger.addHandler(logged)
    try:
        outcome = _MODES[run.case.mode](run.case, run.compensator, settings)
    except Unavailable as exc:
        outcome = {"status": "unavailable", "error": math.nan, "note": str(exc)}
    except Exception as exc:  # noqa: BLE001 - one broken compensator must not stop the grid
        last = traceback.extract_tb(exc.__traceback__)[-1]
        outcome = {"status": "error", "error": math.nan,
                   "note": f"{type(exc).__name__}: {exc} ({last.filename}:{last.lineno})"}
    finally:
        logger.removeHandler(logged)
    return RunResult(run.case.id, run.compensator, log=tuple(dict.fromkeys(logged.messages)),
                     seconds=time.perf_counter() - start,
                     cpu_seconds=time.process_time() - cpu, **outcome)


class _Collector(logging.Handler):
    """Keeps the messages of one run (instead of printing them from every worker)."""

    def __init__(self) -> None:
        super().__init__(logging.INFO)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def run_all(runs: Iterable[Run], settings: Settings = Settings(), jobs: int = 2,
            progress: Callable[[int, int], None] | None = None) -> list[RunResult]:
    """:func:`run_one` of every run, ``jobs`` at a time in worker processes (1: in this
    process); results in the order of ``runs``. ``progress(done, total)`` after each."""
    runs = list(runs)
    results: dict[int, RunResult] = {}

    def finished(i: int, result: RunResult) -> None:
        results[i] = result
        if progress is not None:
            progress(len(results), len(runs))

    if jobs <= 1:
        for i, r in enumerate(runs):
            finished(i, run_one(r, settings))
    else:
        # Closed-loop runs take longest: start them first so the tail of the pool is short.
        order = sorted(range(len(runs)), key=lambda i: runs[i].case.mode != "closed")
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(run_one, runs[i], settings): i for i in order}
            for future in as_completed(futures):
                finished(futures[future], future.result())
    return [results[i] for i in range(len(runs))]


def runs_for(cases: Iterable[Case], compensators: Iterable[str]) -> list[Run]:
    """Every compensator on every case."""
    labels = list(compensators)
    return [Run(case, label) for case in cases for label in labels]

