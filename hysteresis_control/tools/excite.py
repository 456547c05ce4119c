"""``hysteresis-control excite OUT``: write an excitation bag for an identification experiment.

Table 4.1 identifies the actuator open-loop, from u(k) = A sin(k·ts) and the v it
produces. This writes such a command as a bag with one Float64 topic, ``u`` (by default),
stamped every ts; replaying it into ``actuator_plant`` — or a real actuator's driver —
while the recorder runs gives the bag ``identify`` learns from (the plant in lock-step, so
every command is one step, whatever the replay's timing; start the replay once the plant
runs, since a lock-step plant takes commands only from then on)::

    hysteresis-control excite bags/excitation --amplitude 2 --periods 3
    ros2 run hysteresis_control bag_recorder --ros-args -p run_name:=identification
    ros2 run hysteresis_control actuator_plant --ros-args -p duration:=18.85 \
        -p peers.controller:=bag_recorder -p peers.compensator:=bag_recorder
    hysteresis-control play bags/excitation --topics u --no-clock --subscribers 2
    hysteresis-control identify bags/identification

The signal is any reference of :mod:`hysteresis_control.core.references` (the cyclic ones
of chapters 4 and 5, or acyclic ones); only its amplitude is set here.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

__all__ = ["add_arguments", "run", "excitation", "scalable_signals"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``excite``'s options (the subcommand protocol of :mod:`hysteresis_control.cli`)."""
    parser.add_argument("out", type=Path, help="bag directory to create (must not exist)")
    parser.add_argument(
        "--signal",
        choices=scalable_signals(),
        default="sine",
        help="command signal (default: sine, A sin(t) as in Table 4.1)",
    )
    parser.add_argument(
        "--amplitude", type=float, default=2.0, help="amplitude A of the command (default 2)"
    )
    length = parser.add_mutually_exclusive_group()
    length.add_argument(
        "--periods",
        type=float,
        default=None,
        help="length in periods of a cyclic signal (default 3, as Table 4.1)",
    )
    length.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="SECONDS",
        help="length in seconds (needed for an acyclic signal)",
    )
    parser.add_argument(
        "--ts", type=float, default=1e-3, help="sample time in seconds (default 1 ms)"
    )
    parser.add_argument("--topic", default="u", help="topic of the command (default u)")


def scalable_signals() -> list[str]:
    """The reference kinds that have an amplitude to set."""
    from hysteresis_control.core.references import REFERENCE_KINDS

    return sorted(
        k for k, cls in REFERENCE_KINDS.items() if "amplitude" in cls.__dataclass_fields__
    )


def excitation(
    signal: str,
    amplitude: float,
    ts: float,
    periods: float | None = None,
    duration: float | None = None,
) -> np.ndarray:
    """The command u(k) = r(k·ts), k = 1 … n, of ``signal`` scaled to ``amplitude``.

    Starts at k = 1 like Table 4.1's u(k) = A sin(k·ts), so u(0) = 0 is the actuator's rest.

    Raises
    ------
    ValueError
        A non-positive length or ts, or ``periods`` of an acyclic signal.
    """
    from hysteresis_control.core.references import make_reference

    if ts <= 0.0:
        raise ValueError(f"ts = {ts} must be > 0 s")
    reference = make_reference(signal, amplitude=amplitude)
    if duration is None:
        if reference.period is None:
            raise ValueError(f"{signal} is not periodic: give --duration")
        duration = (3.0 if periods is None else periods) * reference.period
    n = int(round(duration / ts))
    if n < 1:
        raise ValueError(f"a length of {duration} s at ts = {ts} s has no samples")
    return np.asarray(reference.value(np.arange(1, n + 1) * ts), dtype=float)


def run(args: argparse.Namespace) -> int:
    """Write the excitation bag: exit status 0, or 2 for a signal without samples (an
    output that exists raises ``BagError``: status 2 as well)."""
    from hysteresis_control.bag.writer import write_trajectory

    try:
        u = excitation(args.signal, args.amplitude, args.ts, args.periods, args.duration)
        meta = {
            "experiment": "excitation",
            "signal": args.signal,
            "amplitude": args.amplitude,
            "ts": args.ts,
        }
        path = write_trajectory(args.out, {args.topic.lstrip("/"): u}, args.ts, meta)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(
        f"{path}: {len(u)} samples of {args.signal} (A = {args.amplitude:g}) "
        f"on /{args.topic.lstrip('/')}, "
        f"{len(u) * args.ts:.3f} s"
    )
    return 0
