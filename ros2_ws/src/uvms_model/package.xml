<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uvms_model</name>
  <version>0.1.0</version>
  <description>Pure Python UVMS plant model: kinematics, dynamics, hydrodynamics, contact, sea current, thrusters.</description>
  <maintainer email="uvms-dev@example.com">UVMS CBF developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- rigid-body engine (Python bindings; PyPI package `pin`, import name `pinocchio`) -->
  <exec_depend>pinocchio</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- an independent rigid-body engine for the URDF check (PyPI only: mujoco; no rosdistro key, named
       NAME-pip by rosdistro's convention) -->
  <test_depend>python3-mujoco-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
