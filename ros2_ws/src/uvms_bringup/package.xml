<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvms_bringup</name>
  <version>0.1.0</version>
  <description>The UVMS node graph: its runners (run_graph, composed, the launch file), the MCAP recorder, the Foxglove bridge and bag replay into a live graph.</description>
  <maintainer email="uvms-dev@example.com">UVMS CBF developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>uvms_msgs</exec_depend>
  <exec_depend>uvms_scenario</exec_depend>
  <exec_depend>uvms_ros_common</exec_depend>
  <exec_depend>uvms_analysis</exec_depend>
  <!-- the switch table; the graph's other nodes: run_graph and the launch file start their executables,
       composed builds their node classes by name -->
  <exec_depend>uvms_cbf_control</exec_depend>
  <exec_depend>uvms_sim</exec_depend>
  <exec_depend>uvms_viz</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rosbags (PyPI only): rosdistro's key -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- foxglove-sdk (PyPI only), the WebSocket server of foxglove_bridge. rosdistro has no key for it
       (rosdep/python.yaml, 2026-08); named by rosdistro's NAME-pip convention. On a full install the
       C++ ros-jazzy-foxglove-bridge does the same job; rosdep install then needs this key skipped. -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <!-- launch/uvms_graph.launch.py (full installs; not on PyPI, so absent in the venv) -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <test_depend>geometry_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
