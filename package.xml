<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hysteresis_control</name>
  <version>0.1.0</version>
  <description>On-line adaptive control of plants preceded by hysteretic actuators: a diagonal recurrent
    neural network (DRNN) inverse compensator and a Gaussian-network sliding-mode controller (GNNC),
    as ROS 2 nodes exchanging std_msgs/Float64 at 1 kHz, with MCAP recording, replay and inspection.</description>
  <maintainer email="maintainers@users.noreply.hysteresiscontrol.example">hysteresis_control maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Runtime: the same set as requirements.txt (test/test_packaging.py compares them). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rmw_fastrtps_cpp</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <!-- Only for `ros2 launch hysteresis_control loop.launch.py` (not on PyPI). -->
  <exec_depend>ros2launch</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- Tests: the same set as requirements-test.txt, less the linter. -->
  <test_depend>builtin_interfaces</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
