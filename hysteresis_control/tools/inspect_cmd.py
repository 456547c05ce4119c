"""``hysteresis-control inspect``: see :mod:`hysteresis_control.bag.inspect`."""

from hysteresis_control.bag.inspect import add_inspect_arguments as add_arguments
from hysteresis_control.bag.inspect import run_inspect as run

__all__ = ["add_arguments", "run"]
