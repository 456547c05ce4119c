# Example 7.2: second-order plant tracking 0.5 sin(t) + 0.5 sin(t/3) (thesis chapter 7).
# Standard ROS 2 parameter file: `ros2 run hysteresis_control <node> --ros-args --params-file THIS`,
# `hysteresis-control simulate --config THIS` and `hysteresis-control bringup --config THIS` read it alike.
# Every parameter, its range and whether it can change at run time: `hysteresis-control params`.
# Tuned to max |x - x_d| <= 0.001 after the first reference period with the DRNN compensator
# (thesis claim: 0.005); values that differ from the thesis say so and why. The thesis's own
# gains are the 'thesis' variant of `hysteresis-control reproduce` (tools/reproduce/chapter7.py).
/**:
  ros__parameters:
    ts: 0.001            # s, the thesis's sample time
    mode: lockstep       # or realtime

/**/actuator_plant:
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

/**/gnnc_controller:
  ros__parameters:
    reference.source: internal
    reference.kind: sum_of_sines
    reference.amplitude: 1.0
    reference.weights: [0.5, 0.5]
    reference.omegas: [1.0, 0.3333333333333333]
    reference.fade_in: 2.0       # s: x_d starts at rest (quintic smoothstep), inside the excluded first period
    controller.kind: gnnc
    gnnc.order: 2
    gnnc.k_d: 100.0      # thesis
    gnnc.k_a: 2000.0     # thesis 50: the network then needs several periods to learn the plant's own
                         # f(x, x') ~ 4.8x' - 18x (max error ~5e-3); 2000 learns it inside one period
    gnnc.k_sl: 10.0      # thesis
    gnnc.phi: 0.005      # thesis
    gnnc.lam: 20.0       # not in the thesis; the floor of x - x_d scales as 1/lambda (10: 1.8e-3, 20: 8.9e-4)
    gnnc.gamma: 0.1      # not in the thesis; a slow h_hat does not chase the not-yet-learnt f
    gnnc.h_max: 10.0     # not in the thesis; bounds h_hat near 1/b ~ 0.9
    gnnc.beta: 2.0
    gnnc.theta: 2.0
    gnnc.truncation: 4
    gnnc.region_nodes: [11.0]  # N = (2(11+4)+1)^2 = 961 nodes, as the thesis

/**/drnn_compensator:
  ros__parameters:
    compensator.kind: drnn
    drnn.correction_chatter: 0.5   # as example 7.1
