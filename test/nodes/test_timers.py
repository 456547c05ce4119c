"""Loop timers run on the steady clock: a frozen or stepped ROS clock cannot stop the loop.

With ``use_sim_time`` and nobody publishing ``/clock``, ROS time stands still at 0 — the
extreme case of a system clock stepped back by NTP, for which rclpy's default (ROS-time)
timers would wait.
"""

from __future__ import annotations

import time

import rclpy
from rclpy.clock import ClockType
from rclpy.parameter import Parameter

from bag_ros_helpers import start_context
from hysteresis_control.nodes.actuator_plant import ActuatorPlant
from hysteresis_control.nodes.drnn_compensator import DRNNCompensatorNode
from hysteresis_control.nodes.executor import make_executor
from hysteresis_control.nodes.gnnc_controller import GNNCController

FROZEN_ROS_TIME = [Parameter("use_sim_time", value=True), Parameter("mode", value="realtime")]


def test_every_loop_node_timer_is_steady():
    context = start_context()
    try:
        nodes = [cls(context=context, parameter_overrides=FROZEN_ROS_TIME)
                 for cls in (ActuatorPlant, GNNCController, DRNNCompensatorNode)]
        for node in nodes:
            clocks = {t.clock.clock_type for t in node.timers}
            assert clocks == {ClockType.STEADY_TIME}, (node.get_name(), clocks)
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def test_real_time_plant_ticks_while_ros_time_stands_still():
    context = start_context()
    try:
        plant = ActuatorPlant(
            context=context,
            parameter_overrides=[*FROZEN_ROS_TIME, Parameter("start_delay", value=0.0)],
        )
        executor = make_executor("events", context=context)
        executor.add_node(plant)
        plant._ready()  # as if its peers had joined: start, then the 1 kHz tick timer
        deadline = time.monotonic() + 60.0  # only ends a hung test; nothing is timed
        while plant.k <= 200 and time.monotonic() < deadline:
            executor.spin_once(0.05)
        assert plant.k > 200, plant.k  # the loop stepped on its steady timer...
        assert plant.get_clock().now().nanoseconds == 0  # ...while ROS time did not move
        executor.shutdown()
        plant.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
