<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvms_campaign</name>
  <version>0.1.0</version>
  <description>Randomized paired safety campaigns of headless runs: spec, sampler, task, local / Dask runner, SQLite store, report; and the physical current limit tool.</description>
  <maintainer email="uvms-dev@example.com">UVMS CBF developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>uvms_scenario</exec_depend>
  <exec_depend>uvms_headless</exec_depend>
  <exec_depend>uvms_analysis</exec_depend>
  <exec_depend>uvms_cbf_control</exec_depend>
  <exec_depend>uvms_ros_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- dask.distributed, for campaign run with a scheduler address. rosdistro has no key for it; the
       key is named after the Debian package (python3-distributed in Debian 12; it pulls python3-dask).
       Until rosdistro has it, rosdep install needs it in its skip-keys option. -->
  <exec_depend>python3-distributed</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
