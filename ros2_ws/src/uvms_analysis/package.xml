<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvms_analysis</name>
  <version>0.1.0</version>
  <description>The analysis of one run, without ROS: bag reading, the run's arrays (RunArrays, shared with the headless loop), its metrics, THE safety verdict, figures, comparison of two runs, offline regression of the controller core.</description>
  <maintainer email="uvms-dev@example.com">UVMS CBF developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uvms_msgs</exec_depend>
  <exec_depend>uvms_scenario</exec_depend>
  <exec_depend>uvms_ros_common</exec_depend>
  <exec_depend>uvms_cbf_control</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- rosbags (PyPI only): rosdistro's key -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>
  <!-- test_regress builds the bag it re-runs from the plant model -->
  <test_depend>uvms_model</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
