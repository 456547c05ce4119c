"""Launch the hysteresis loop: recorder, compensator, controller, actuator+plant.

Equivalent to ``hysteresis-control bringup`` for users with a full ROS 2 install::

    ros2 launch hysteresis_control loop.launch.py config:=/path/to/example_7_3.yaml mode:=realtime
    ros2 launch hysteresis_control loop.launch.py record:=false duration:=0.0

Arguments: ``config`` (parameter YAML, default the package's example_7_1.yaml), ``mode``
(lockstep|realtime), ``duration`` (simulated s, 0 = until Ctrl-C), ``record`` (true|false),
``bag_dir``, ``namespace``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, EmitEvent, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description():
    share = get_package_share_directory("hysteresis_control")
    config = LaunchConfiguration("config")
    mode = LaunchConfiguration("mode")
    namespace = LaunchConfiguration("namespace")
    common = [config, {"mode": mode}]

    def loop_node(executable, extra=()):
        return Node(package="hysteresis_control", executable=executable, name=executable,
                    namespace=namespace, parameters=[*common, *extra], output="screen")

    plant = loop_node("actuator_plant", [{"duration": LaunchConfiguration("duration")}])
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "config", default_value=os.path.join(share, "config", "example_7_1.yaml")
            ),
            DeclareLaunchArgument("mode", default_value="lockstep"),
            DeclareLaunchArgument("duration", default_value="20.0"),
            DeclareLaunchArgument("record", default_value="true"),
            DeclareLaunchArgument("bag_dir", default_value="bags"),
            DeclareLaunchArgument("namespace", default_value=""),
            Node(
                package="hysteresis_control",
                executable="bag_recorder",
                name="bag_recorder",
                namespace=namespace,
                condition=IfCondition(LaunchConfiguration("record")),
                parameters=[
                    {
                        "output_dir": LaunchConfiguration("bag_dir"),
                        "mode": mode,
                        "config_file": config,
                    }
                ],
                output="screen",
            ),
            loop_node("drnn_compensator"),
            loop_node("gnnc_controller"),
            plant,
            # A run with a duration ends when the plant has finished its last step.
            RegisterEventHandler(
                OnProcessExit(target_action=plant, on_exit=[EmitEvent(event=Shutdown())])
            ),
        ]
    )
