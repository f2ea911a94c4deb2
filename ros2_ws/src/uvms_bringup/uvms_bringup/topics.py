"""The project's topics and their types: one table for the recorder, replay, analysis and tests.

Names and semantics are documented in docs/core-api.md and README.md ('Topics').
"""
# topic -> ROS 2 type name (package/msg/Type)
PROJECT_TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/uvms/joint_states': 'sensor_msgs/msg/JointState',
    '/uvms/odom': 'nav_msgs/msg/Odometry',
    '/uvms/wrench': 'geometry_msgs/msg/WrenchStamped',
    '/uvms/contact_true': 'uvms_msgs/msg/ContactState',
    '/uvms/sim_status': 'uvms_msgs/msg/SimStatus',
    '/uvms/zeta_r': 'uvms_msgs/msg/ReferenceVelocity',
    '/uvms/kinematic_status': 'uvms_msgs/msg/KinematicStatus',
    '/uvms/tau': 'uvms_msgs/msg/GeneralizedForce',
    '/uvms/controller_status': 'uvms_msgs/msg/ControllerStatus',
}

# Topics the simulator publishes (what `replay` republishes into a live graph).
PLANT_TOPICS = ('/clock', '/uvms/joint_states', '/uvms/odom', '/uvms/wrench', '/uvms/contact_true')


def message_class(type_name):
    """'pkg/msg/Type' -> the rclpy message class (imports the generated Python module)."""
    import importlib
    pkg, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
