"""ROS-free core: hysteresis models, plants, DRNN, GNNC, references, metrics, simulator."""
