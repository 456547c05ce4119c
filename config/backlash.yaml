# A geared drive with backlash: gear play of 0.1 command units in front of a motor + load
# x'' + 5 x' = v (continuous, discretised by zero-order hold at ts), tracking sin(t).
# Standard ROS 2 parameter file; `hysteresis-control params` lists every parameter.
/**:
  ros__parameters:
    ts: 0.001
    mode: lockstep

/**/actuator_plant:
  ros__parameters:
    actuator.model: backlash
    actuator.backlash_width: 0.1
    actuator.backlash_slope: 1.0
    actuator.initial_contact: centre
    actuator.command_min: -20.0
    actuator.command_max: 20.0
    plant.continuous: true
    plant.numerator: [1.0]
    plant.denominator: [1.0, 5.0, 0.0]

/**/gnnc_controller:
  ros__parameters:
    reference.source: internal
    reference.kind: sine
    reference.amplitude: 1.0
    reference.omega: 1.0
    reference.fade_in: 2.0       # s: x_d starts at rest (quintic smoothstep)
    controller.kind: gnnc
    gnnc.order: 2
    gnnc.k_d: 100.0
    gnnc.k_a: 2000.0     # as examples 7.1/7.2 (thesis 50): max |x - x_d| after 1 period 4.0e-3 -> 4.4e-4
    gnnc.k_sl: 10.0
    gnnc.phi: 0.005
    gnnc.lam: 20.0
    gnnc.gamma: 0.1
    gnnc.h_max: 10.0

/**/drnn_compensator:
  ros__parameters:
    compensator.kind: drnn
