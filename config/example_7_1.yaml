# Example 7.1: second-order plant tracking sin(t) (thesis chapter 7).
# Standard ROS 2 parameter file: `ros2 run hysteresis_control <node> --ros-args --params-file THIS`,
# `hysteresis-control simulate --config THIS` and `hysteresis-control bringup --config THIS` read it alike.
# Every parameter, its range and whether it can change at run time: `hysteresis-control params`.
/**:
  ros__parameters:
    ts: 0.001            # s, the thesis's sample time
    mode: lockstep       # or realtime

actuator_plant:
  ros__parameters:
    actuator.model: duhem          # modified Duhem model (4.2), thesis parameters
    actuator.alpha: 1.0
    actuator.c: 3.1635
    actuator.b1: 0.345
    actuator.v0: 0.0
    actuator.command_min: -10.0
    actuator.command_max: 10.0
    plant.numerator: [5.4735, 5.464]
    plant.denominator: [1.0, -1.9948, 0.99478]
    plant.delay: 1
    plant.gain: 1.0e-7

gnnc_controller:
  ros__parameters:
    reference.source: internal
    reference.kind: sine
    reference.amplitude: 1.0
    reference.omega: 1.0
    controller.kind: gnnc
    gnnc.order: 2
    gnnc.k_d: 100.0
    gnnc.k_a: 50.0
    gnnc.k_sl: 10.0
    gnnc.phi: 0.005
    gnnc.beta: 2.0
    gnnc.theta: 2.0
    gnnc.truncation: 4
    gnnc.region_nodes: [11.0]  # N = (2(11+4)+1)^2 = 961 nodes for n = 2

drnn_compensator:
  ros__parameters:
    compensator.kind: drnn
