<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvms_ros_common</name>
  <version>0.1.0</version>
  <description>Shared ROS 2 plumbing of the UVMS nodes: parameter schema (declare once, validate, generate --help), node runtime, topic table, message conversions and input validation.</description>
  <maintainer email="uvms-dev@example.com">UVMS CBF developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uvms_model</exec_depend>
  <exec_depend>uvms_scenario</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>uvms_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- on a full ROS 2 install the real tf2_msgs; here the vendored copy (repository vendor/tf2_msgs) -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
