# Example 7.3: third-order plant tracking sin(t) (thesis chapter 7).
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
    plant.numerator: [0.0333, 0.1330, 0.0332]
    plant.denominator: [1.0, -2.9950, 2.9900, -0.9950]
    plant.delay: 1
    plant.gain: 1.0e-8

/**/gnnc_controller:
  ros__parameters:
    reference.source: internal
    reference.kind: sine
    reference.amplitude: 1.0
    reference.omega: 1.0
    reference.fade_in: 2.0       # s: x_d starts at rest (quintic smoothstep), inside the excluded first period
    controller.kind: gnnc
    gnnc.order: 3
    gnnc.k_d: 300.0      # thesis 220. The DRNN loop's margin over the uncompensated one at the same gains
                         # is then >= 10x (7.8x at 220). Higher k_d tracks a little better but rides out
                         # a 334 ms command gap (100 ms hold, then safe_command) no more: 300 and 220
                         # end at 8e-5 / 1.1e-4 without a fallback, 400 and 500 at 0.54 and 0.11
                         # (simulated). With k_sl 40 instead of 20, 300 ran away.
    gnnc.k_a: 0.01       # thesis
    gnnc.k_sl: 20.0      # thesis
    gnnc.phi: 0.005      # thesis
    gnnc.gamma: 0.1      # not in the thesis (default 1): with 1 and m_3 = 11 the faded-in start drives
                         # h_hat up, w chatters, and the DRNN falls back and the loop diverges at t ~ 2 s
    gnnc.h_max: 10.0     # not in the thesis; bounds h_hat near 1/b ~ 0.5
    gnnc.beta: 2.0
    gnnc.theta: 2.0
    gnnc.truncation: 4
    gnnc.region_nodes: [11.0, 11.0, 16.0]  # thesis-sized in x, x'; stretched along x'' (|x''| <= 1.67 in A_d)
                         # so the fade-in's x_d'' (up to ~1.2) stays out of the sliding band, where
                         # k_sl/phi = 4000 gives a loop gain of 8 per sample and chatters. N = 31*31*41

/**/drnn_compensator:
  ros__parameters:
    compensator.kind: drnn
