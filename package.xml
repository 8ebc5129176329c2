<?xml version="1.0"?>
<package format="3">
  <name>tire_enveloping</name>
  <version>0.1.0</version>
  <description>Asymmetric tyre enveloping at low speed: tandem-cam effective road plane and vertical force with stress softening, as a ROS 2 node and an offline tool (replay, fit, diagnose, synth, benchmark).</description>
  <maintainer email="maintainer@example.com">tire_enveloping maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>tire_enveloping_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- rosbags, mcap and mcap-ros2-support have no rosdep keys: pip install -r requirements.txt -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
