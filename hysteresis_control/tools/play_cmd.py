"""``hysteresis-control play``: see :mod:`hysteresis_control.nodes.bag_player`."""

from hysteresis_control.nodes.bag_player import add_play_arguments as add_arguments
from hysteresis_control.nodes.bag_player import run_play as run

__all__ = ["add_arguments", "run"]
