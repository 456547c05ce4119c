"""hysteresis_control: DRNN hysteresis compensation and GNNC tracking control for ROS 2."""

__version__ = "0.1.0"
