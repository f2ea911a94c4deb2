"""The project's topics and their types: the one table every node, the recorder, replay, the analysis
and the tests take names from. Semantics are documented in docs/core-api.md and README.md ('Topics').

The project's own topics are RELATIVE names (``joint_states``, ``tau``, ...): a node resolves them in
its namespace, ``/uvms`` by default (``DEFAULT_NAMESPACE``; ``--ros-args -r __ns:=/NS`` or
``run_graph --namespace NS`` moves a whole graph), so the default absolute names are ``/uvms/...``.
``/clock``, ``/diagnostics`` (and ``/tf``, ``/tf_static``) stay global, as ROS conventions require.
Bags hold absolute names; ``absolute(name, namespace)`` gives the name a topic has in a bag or a graph.
"""

import importlib

DEFAULT_NAMESPACE = "/uvms"

CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"
JOINT_STATES = "joint_states"
ODOM = "odom"
WRENCH = "wrench"
CONTACT_TRUE = "contact_true"
SIM_STATUS = "sim_status"
ZETA_R = "zeta_r"
KINEMATIC_STATUS = "kinematic_status"
TAU = "tau"
CONTROLLER_STATUS = "controller_status"
APPLIED_COMMAND = "applied_command"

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
    APPLIED_COMMAND: "uvms_msgs/msg/AppliedCommand",
    DIAGNOSTICS: "diagnostic_msgs/msg/DiagnosticArray",
}

# The scene (uvms_viz scene_publisher): the robot description and its transforms, as robot_state_publisher
# publishes them, and markers of the task; recorded with the project topics when published.
TF = "/tf"
TF_STATIC = "/tf_static"
ROBOT_DESCRIPTION = "/robot_description"
SCENE_MARKERS = "scene_markers"  # relative, in the graph's namespace like the project topics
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
# Relative: each namespace (each graph) has its own handshake.
READY = "ready"

# Topics the simulator publishes (what `replay` republishes into a live graph).
PLANT_TOPICS = (CLOCK, JOINT_STATES, ODOM, WRENCH, CONTACT_TRUE)


def normalize_namespace(namespace) -> str:
    """'uvms', '/uvms', '/uvms/' -> '/uvms'; '' or '/' -> '/' (the root namespace)."""
    parts = [p for p in str(namespace).split("/") if p]
    return "/" + "/".join(parts)


def absolute(name, namespace=DEFAULT_NAMESPACE) -> str:
    """The absolute name of a topic in ``namespace`` (absolute names are returned as they are)."""
    if name.startswith("/"):
        return name
    ns = normalize_namespace(namespace)
    return f"{ns.rstrip('/')}/{name}"


def namespaces_of(topic_types) -> list:
    """Namespaces in which a mapping {absolute topic: type} holds project topics of the project's types,
    most topics first (pure: how a bag's or a graph's namespaces are found)."""
    found = {}
    for topic, type_name in topic_types.items():
        for name, expected in PROJECT_TOPICS.items():
            if name.startswith("/") or type_name != expected or not topic.endswith("/" + name):
                continue
            ns = normalize_namespace(topic[: -len(name) - 1])
            found[ns] = found.get(ns, 0) + 1
    return sorted(found, key=lambda ns: (-found[ns], ns))


def message_class(type_name):
    """'pkg/msg/Type' -> the rclpy message class (imports the generated Python module)."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
