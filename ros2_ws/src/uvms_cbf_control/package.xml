<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvms_cbf_control</name>
  <version>0.1.0</version>
  <description>CBF controller core (kinematic and dynamic layers, OSQP torque QP) and its kinematic_cbf / dynamic_cbf nodes.</description>
  <maintainer email="uvms-dev@example.com">UVMS CBF developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uvms_msgs</exec_depend>
  <exec_depend>uvms_model</exec_depend>
  <exec_depend>uvms_scenario</exec_depend>
  <exec_depend>uvms_ros_common</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- OSQP (PyPI: osqp). rosdistro has no rosdep key for it (none in rosdep/*.yaml) and Debian 12 does not
       package it, so the key is named by rosdistro's convention for PyPI-only packages (NAME-pip, like
       python3-rosbags-pip). Until such a key exists, rosdep install needs it in its skip-keys option and
       osqp comes from pip (into a venv on Ubuntu 24.04). -->
  <exec_depend>python3-osqp-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
