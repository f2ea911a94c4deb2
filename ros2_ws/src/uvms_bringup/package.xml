<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvms_bringup</name>
  <version>0.1.0</version>
  <description>Scenario files, graph runner, MCAP recorder and bag analysis / replay / regression for the UVMS graph.</description>
  <maintainer email="uvms-dev@example.com">UVMS CBF developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uvms_msgs</exec_depend>
  <exec_depend>uvms_model</exec_depend>
  <exec_depend>uvms_cbf_control</exec_depend>
  <exec_depend>uvms_sim</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
