"""The project's topics and their types: the one table every node, the recorder, replay, the analysis
and the tests take names from. Semantics are documented in docs/core-api.md and README.md ('Topics')."""

import importlib

CLOCK = "/clock"
JOINT_STATES = "/uvms/joint_states"
ODOM = "/uvms/odom"
WRENCH = "/uvms/wrench"
CONTACT_TRUE = "/uvms/contact_true"
SIM_STATUS = "/uvms/sim_status"
ZETA_R = "/uvms/zeta_r"
KINEMATIC_STATUS = "/uvms/kinematic_status"
TAU = "/uvms/tau"
CONTROLLER_STATUS = "/uvms/controller_status"

# topic -> ROS 2 type name (package/msg/Type)
PROJECT_TOPICS = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    JOINT_STATES: "sensor_msgs/msg/JointState",
    ODOM: "nav_msgs/msg/Odometry",
    WRENCH: "geometry_msgs/msg/WrenchStamped",
    CONTACT_TRUE: "uvms_msgs/msg/ContactState",
    SIM_STATUS: "uvms_msgs/msg/SimStatus",
    ZETA_R: "uvms_msgs/msg/ReferenceVelocity",
    KINEMATIC_STATUS: "uvms_msgs/msg/KinematicStatus",
    TAU: "uvms_msgs/msg/GeneralizedForce",
    CONTROLLER_STATUS: "uvms_msgs/msg/ControllerStatus",
}

# The scene (uvms_viz scene_publisher): the robot description and its transforms, as robot_state_publisher
# publishes them, and markers of the task; recorded with the project topics when published.
TF = "/tf"
TF_STATIC = "/tf_static"
ROBOT_DESCRIPTION = "/robot_description"
SCENE_MARKERS = "/uvms/scene_markers"
SCENE_TOPICS = {
    TF: "tf2_msgs/msg/TFMessage",
    TF_STATIC: "tf2_msgs/msg/TFMessage",
    ROBOT_DESCRIPTION: "std_msgs/msg/String",
    SCENE_MARKERS: "visualization_msgs/msg/MarkerArray",
}
# Published once, transient local (latched): a subscriber needs a transient-local subscription
LATCHED_TOPICS = frozenset({TF_STATIC, ROBOT_DESCRIPTION})

# Start-up handshake (not recorded): a node publishes its name here, latched, once every one of its
# subscriptions has matched a publisher; the simulator starts sim time when its wait_for_nodes are ready.
READY = "/uvms/ready"

# Topics the simulator publishes (what `replay` republishes into a live graph).
PLANT_TOPICS = (CLOCK, JOINT_STATES, ODOM, WRENCH, CONTACT_TRUE)


def message_class(type_name):
    """'pkg/msg/Type' -> the rclpy message class (imports the generated Python module)."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
