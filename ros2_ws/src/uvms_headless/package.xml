<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvms_headless</name>
  <version>0.1.0</version>
  <description>The closed loop without DDS (the controller core, the true plant and the F/T sensor stepped as the node graph steps them), its report (the analysis of uvms_analysis) and the headless and check_scenario tools.</description>
  <maintainer email="uvms-dev@example.com">UVMS CBF developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uvms_model</exec_depend>
  <exec_depend>uvms_scenario</exec_depend>
  <exec_depend>uvms_cbf_control</exec_depend>
  <exec_depend>uvms_analysis</exec_depend>
  <exec_depend>uvms_ros_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-scipy</test_depend>
  <test_depend>python3-yaml</test_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
