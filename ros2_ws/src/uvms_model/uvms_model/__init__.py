"""uvms_model: pure-Python UVMS plant model (no rclpy).

Modules: params (YAML -> validated dataclasses), model (kinematics + paper eq. (7) dynamics, Pinocchio
rigid-body engine + numpy hydrodynamics), reference (independent numpy RNEA oracle for tests),
thrusters, contact, sensor, current, plant, initial, frames (frame and joint names), urdf (the URDF
generator). See README.md and docs/core-api.md.
"""
