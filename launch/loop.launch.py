"""Launch the hysteresis loop: recorder, compensator, controller, actuator+plant.

The same processes and parameters as ``hysteresis-control bringup``, for users with a full
ROS 2 install (both read :func:`hysteresis_control.launch_description.loop_description`)::

    ros2 launch hysteresis_control loop.launch.py config:=/path/to/example_7_3.yaml mode:=realtime
    ros2 launch hysteresis_control loop.launch.py record:=false duration:=0.0

Arguments: ``config`` (parameter YAML, default the package's example_7_1.yaml), ``mode``
(lockstep|realtime), ``duration`` (simulated s, 0 = until Ctrl-C), ``record`` (true|false),
``composed`` (true|false: the three loop nodes in one process), ``rt_priority`` (SCHED_FIFO
priority of the loop processes; empty: the file's), ``bag_dir``, ``namespace``. A run with a
duration ends when the plant has taken its last step.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from hysteresis_control.launch_description import loop_description


def _true(text: str) -> bool:
    return text.strip().lower() in ("true", "1", "yes")


def _processes(context):
    """The description's processes, with the launch arguments' values of this launch."""

    def arg(name):
        return LaunchConfiguration(name).perform(context)

    priority = arg("rt_priority").strip()
    nodes = loop_description(mode=arg("mode"), duration=float(arg("duration")),
                             record=_true(arg("record")), composed=_true(arg("composed")),
                             realtime_priority=int(priority) if priority else None,
                             bag_dir=arg("bag_dir"))
    actions = []
    for spec in nodes:
        files = [arg("config")] if spec.uses_config else []
        node = Node(package="hysteresis_control", executable=spec.executable,
                    namespace=arg("namespace"), parameters=[*files, dict(spec.parameters)],
                    output="screen")
        actions.append(node)
        if spec.owns_time:
            actions.append(RegisterEventHandler(
                OnProcessExit(target_action=node, on_exit=[EmitEvent(event=Shutdown())])))
    return actions


def generate_launch_description():
    share = get_package_share_directory("hysteresis_control")
    default_config = os.path.join(share, "config", "example_7_1.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("config", default_value=default_config),
        DeclareLaunchArgument("mode", default_value="lockstep"),
        DeclareLaunchArgument("duration", default_value="20.0"),
        DeclareLaunchArgument("record", default_value="true"),
        DeclareLaunchArgument("composed", default_value="false"),
        DeclareLaunchArgument("rt_priority", default_value=""),
        DeclareLaunchArgument("bag_dir", default_value="bags"),
        DeclareLaunchArgument("namespace", default_value=""),
        OpaqueFunction(function=_processes),
    ])
