"""``hysteresis-control identify BAG``: learn the actuator from a recorded run.

1. Trains the DRNN identifier of chapter 4 (DRNNI, inputs u(k), v(k−1), bias) on the
   bag's ``u`` (``u_applied`` of a real-time bag) and ``v`` and reports the Table 4.1
   metric: max |v − y_m| over the last reference period (or the last fifth of the data),
   as % of the range of v.
2. Fits the Duhem parameters (α, c, B1) of (4.2) by recursive least squares — (4.2) is
   linear in (αc, α, B1) — the slope model the compensator's learning rule uses.
3. Trains the inverse compensator (DRNNC, chapter 5) in closed loop against that fitted
   actuator on the recorded w (or v), run forth and back ``passes`` times, and saves its
   weights as a checkpoint, so
   ``drnn_compensator`` starts warm: ``-p checkpoint.file:=<that file>``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["add_arguments", "run", "identify", "moving_span"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="bag directory or .mcap file with u and v topics")
    parser.add_argument("--out", type=Path, default=None,
                        help="compensator checkpoint to write (default: <bag>_drnn.json)")
    parser.add_argument("--variant", choices=("fixed", "adaptive"), default="fixed",
                        help="DRNNI variant of chapter 4 (default: fixed input weights, 4.25–4.40)")
    parser.add_argument(
        "--passes",
        type=int,
        default=2,
        help="passes of the compensator over the recorded w (forth, back, forth, ...)",
    )
    parser.add_argument("--json", action="store_true", help="print the report as JSON")


def moving_span(u: np.ndarray) -> slice:
    """The samples from the command's first change to its last (all of ``u`` if it never moves)."""
    changes = np.flatnonzero(np.diff(u))
    return slice(int(changes[0]), int(changes[-1]) + 2) if len(changes) else slice(0, len(u))


def identify(
    u: np.ndarray,
    v: np.ndarray,
    w: np.ndarray | None,
    ts: float,
    variant: str = "fixed",
    passes: int = 2,
    period: float | None = None,
) -> tuple[dict[str, Any], dict]:
    """Identifier metric, fitted Duhem parameters and a trained compensator state from data.

    ``period`` is the reference's (the metric's window is its last one); ``None`` takes the
    command's own dominant period over the span where it moves, as an excitation has no
    reference, and a command without one is judged on its last fifth.
    """
    from hysteresis_control.bag.loop_metrics import dominant_period
    from hysteresis_control.core.compensator import compensate
    from hysteresis_control.core.drnn import DRNNIdentifier
    from hysteresis_control.core.drnn_compensator import DRNNCompensator
    from hysteresis_control.core.duhem_rls import DuhemParameterRLS
    from hysteresis_control.core.hysteresis import DuhemHysteresis

    if passes < 1:
        raise ValueError(f"passes = {passes} must be >= 1")
    n = min(len(u), len(v))
    u, v = u[:n], v[:n]
    # Table 4.1's identifier with the normalised rate: with Θ of a closed-loop recording
    # (|v| ~ 20) the thesis rate (4.22) is too small to follow.
    ident = DRNNIdentifier.for_data(u, v, variant)
    # One on-line pass: on an open-loop excitation it meets Table 4.1's target. On the shipped
    # closed-loop bag (0.10 %) replaying 2, 4 or 8 times forward did not help (measured), so it
    # is not under-training: the maximum sits at a full-rate command reversal (Δu from +0.1 to
    # −0.1 in one step), which the inputs u(k), v(k−1) alone cannot anticipate.
    y_m = np.array([ident.step(a, b) for a, b in zip(u.tolist(), v.tolist())])
    # Table 4.1's window is the last reference period once the identifier has seen a few;
    # a shorter bag is judged on its last fifth. Both end where the command last moved: an
    # experiment's recording goes on while the actuator rests, and a rest is no test.
    moving = moving_span(u)
    end, length = moving.stop, moving.stop - moving.start
    if period is None:
        period = dominant_period(u[moving], ts)
    tail = round(period / ts) if period and length * ts >= 3 * period else max(1, length // 5)
    window = slice(end - tail, end)
    v_range = float(np.ptp(v[moving])) or 1.0
    ident_error = float(np.max(np.abs(v[window] - y_m[window])))

    slopes = DuhemParameterRLS()
    for k in range(1, n):
        slopes.update(u[k] - u[k - 1], u[k - 1], v[k - 1], v[k] - v[k - 1])
    alpha, c, b1 = slopes.params()

    target = (w if w is not None and len(w) >= n else v)[:n]
    actuator = DuhemHysteresis(alpha, c, b1) if alpha > 0 else DuhemHysteresis(0.0, 0.0, b1 or 1.0)
    comp = DRNNCompensator()
    # The recorded w, repeated back and forth so the command path stays continuous at the joins.
    path = np.concatenate([target if i % 2 == 0 else target[::-1] for i in range(passes)])
    residual = path - compensate(comp, actuator, path)[1]
    report = {
        "samples": n,
        "metric_window_s": [window.start * ts, window.stop * ts],
        "identifier_variant": variant,
        "identifier_max_error": ident_error,
        "identifier_max_error_percent": 100.0 * ident_error / v_range,
        "table_4_1_target_percent": 0.05,
        "duhem_fit": {"alpha": alpha, "c": c, "b1": b1},
        "compensator_residual_percent": 100.0 * float(np.max(np.abs(residual[-tail:]))) / v_range,
    }
    return report, comp.state_dict()


def run(args: argparse.Namespace) -> int:
    from hysteresis_control.bag.errors import BagError
    from hysteresis_control.bag.inspect import sample_time
    from hysteresis_control.bag.loop_metrics import dominant_period, signal
    from hysteresis_control.bag.reader import read_bag
    from hysteresis_control.core.checkpoint import save_checkpoint

    try:
        bag = read_bag(args.bag)
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    # A real-time bag's u_applied is what the actuator did at each tick (u skips held ticks,
    # so its k-th sample is not the command behind the k-th v).
    applied, u, v, w = (signal(bag, name) for name in ("u_applied", "u", "v", "w"))
    u = u if applied is None else applied
    if u is None or v is None:
        print(
            f"error: {args.bag}: needs both 'u' and 'v' topics to identify the actuator",
            file=sys.stderr,
        )
        return 2
    ts = sample_time(bag)
    reference = signal(bag, "reference")
    period = dominant_period(reference, ts) if reference is not None else None
    try:
        report, state = identify(u, v, w, ts, args.variant, args.passes, period)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = args.out or Path(str(args.bag).rstrip("/") + "_drnn.json")
    save_checkpoint(out, "drnn", state)
    report["checkpoint"] = str(out)
    report["warm_start"] = (
        f"ros2 run hysteresis_control drnn_compensator --ros-args -p checkpoint.file:={out}"
    )
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for key, value in report.items():
            print(f"{key}: {value:.6g}" if isinstance(value, float) else f"{key}: {value}")
    return 0
