"""scene_publisher: the robot description, its transforms and the task scene, for RViz / Foxglove (live
or replayed from a bag) - robot_state_publisher plus markers.

Thin shell: the URDF comes from uvms_scenario.robot_description (the run's scenario), the transforms
from uvms_viz.kinematic_tree (the URDF's joints at the simulator's joint states, the floating base from
its odometry), the markers from uvms_viz.scene_geometry; this node converts messages and publishes.
It knows no controller: it reads the simulator's topics only.
"""

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import MarkerArray

from uvms_model import frames
from uvms_msgs.msg import ContactState
from uvms_ros_common import msg_conversions as mc
from uvms_ros_common import topics
from uvms_ros_common.graph_node import GraphNode
from uvms_ros_common.node_runtime import (
    NODE_OPTIONS,
    Throttle,
    announce_ready_when_matched,
    assemble_scenario_parameter,
    run_node,
)
from uvms_ros_common.parameter_schema import Param, ParameterValueError, declare_all, render_help
from uvms_scenario.robot_description import robot_description
from uvms_viz.kinematic_tree import KinematicTree, Transform, vehicle_transform
from uvms_viz.scene_geometry import SceneConfig, TaskScene, scene_state
from uvms_viz.scene_messages import scene_markers, static_markers, tf_message

PARAMETERS = (
    Param("scenario", "paper", "scenario name (uvms_scenario share/scenarios) or path to a YAML file"),
    Param(
        "tf_rate_hz",
        50.0,
        f"{topics.TF} rate, Hz of sim time (a decimation of the states)",
        low=0.1,
        high=1e3,
    ),
    Param("marker_rate_hz", 10.0, f"{topics.SCENE_MARKERS} rate, Hz of sim time", low=0.1, high=1e3),
    Param("force_scale", 0.1, "force arrow length per newton, m/N", low=1e-4, high=10.0),
    Param("wall_size", 0.6, "side of the drawn wall square, m", low=0.01, high=100.0),
    Param("path_step", 0.1, "sampling step of the drawn desired path, s", low=1e-3, high=10.0),
)

HELP = render_help(
    "scene_publisher",
    "Publish the UVMS robot description (URDF of the scenario: joint names of the joint states, the\n"
    "scenario's joint limits), its transforms (as robot_state_publisher would) and markers of the task\n"
    "(wall, desired path and point, position-bound box, measured and true contact force).",
    PARAMETERS,
    subscribes=(
        f"{topics.ODOM} (nav_msgs/Odometry)",
        f"{topics.JOINT_STATES} (sensor_msgs/JointState)",
        f"{topics.WRENCH} (geometry_msgs/WrenchStamped)",
        f"{topics.CONTACT_TRUE} (uvms_msgs/ContactState)",
    ),
    publishes=(
        f"{topics.ROBOT_DESCRIPTION} (std_msgs/String, transient local)",
        f"{topics.TF_STATIC} (tf2_msgs/TFMessage, transient local: the URDF's fixed joints, world -> "
        "world_ned)",
        f"{topics.TF} (tf2_msgs/TFMessage: world_ned -> base_link and the arm joints, stamped with the "
        "state's sim time)",
        f"{topics.SCENE_MARKERS} (visualization_msgs/MarkerArray, frame world_ned)",
    ),
    notes="Frames: world (ENU, for viewers) -> world_ned {I} -> base_link (REP 103, FLU) ->\n"
    "base_link_frd {B} -> arm_base -> link1..link4 -> tool {E}, ft_sensor {S}. A state is drawn once\n"
    "odometry and joint states of one stamp are in; the rates decimate by sim time, so a replayed bag\n"
    "shows the same. Inputs arrive serialized and are deserialized (and checked) only when drawn: the\n"
    "states at tf_rate_hz, the newest wrench and contact at marker_rate_hz.",
)

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
INPUT = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class ScenePublisher(GraphNode):
    def __init__(self):
        super().__init__("scene_publisher", **NODE_OPTIONS)
        p = declare_all(self, PARAMETERS)
        scenario, assembly = assemble_scenario_parameter(p["scenario"])
        urdf = robot_description(scenario)
        self.tree = KinematicTree.from_urdf(urdf)
        if self.tree.joint_names != tuple(mc.JOINT_NAMES):
            raise ParameterValueError(f"URDF joints {self.tree.joint_names} differ from {mc.JOINT_NAMES}")
        config = SceneConfig(p["force_scale"], p["wall_size"], 0.01, p["path_step"])
        self.task = TaskScene.of(
            assembly.plane,
            assembly.reference,
            scenario.bounds.M_lo,
            scenario.bounds.M_hi,
            scenario.duration,
            config,
        )
        self.tf_period_ns = int(round(1e9 / p["tf_rate_hz"]))
        self.marker_period_ns = int(round(1e9 / p["marker_rate_hz"]))
        self.throttle = Throttle(2.0)
        self.rejected = 0
        # The inputs arrive serialized (raw subscriptions) and are deserialized only when drawn: the states
        # at tf_rate_hz of their 100 Hz, the wrench and the contact at marker_rate_hz of their 100 / 200 Hz.
        self.odom = self.joints = None  # (stamp_ns, serialized message), newest
        self.wrench_cdr = self.contact_cdr = None  # serialized, newest, not yet read
        self.wrench_S = self.contact = None  # newest valid measured wrench (6,); (p_I, lambda_I) ground truth
        self.last_tf_ns = self.last_marker_ns = None
        self.static_markers = None  # (wall, path) markers, built at the first draw (scene_messages)

        self.pub_description = self.create_publisher(String, topics.ROBOT_DESCRIPTION, LATCHED)
        self.pub_static = self.create_publisher(TFMessage, topics.TF_STATIC, LATCHED)
        self.pub_tf = self.create_publisher(TFMessage, topics.TF, RELIABLE)
        self.pub_markers = self.create_publisher(MarkerArray, topics.SCENE_MARKERS, RELIABLE)
        self.pub_description.publish(String(data=urdf))
        world = Transform(frames.FRAME_WORLD_ENU, frames.FRAME_WORLD, frames.R_ENU_NED, np.zeros(3))
        self.pub_static.publish(tf_message([world, *self.tree.static_transforms()], 0))
        subs = [
            self.create_subscription(Odometry, topics.ODOM, self._on_odom, INPUT, raw=True),
            self.create_subscription(JointState, topics.JOINT_STATES, self._on_joints, INPUT, raw=True),
            self.create_subscription(WrenchStamped, topics.WRENCH, self._on_wrench, INPUT, raw=True),
            self.create_subscription(ContactState, topics.CONTACT_TRUE, self._on_contact, INPUT, raw=True),
        ]
        announce_ready_when_matched(self, subs)
        self.get_logger().info(
            f"scenario {scenario.name!r}: robot description with joints {', '.join(self.tree.joint_names)}; "
            f"{topics.TF} at {p['tf_rate_hz']:g} Hz, {topics.SCENE_MARKERS} at {p['marker_rate_hz']:g} Hz"
        )

    # ------------------------------------------------------------------ inputs
    def _reject(self, topic, exc):
        self.rejected += 1
        if self.throttle.ready(topic):
            self.get_logger().warn(f"rejected {topic} ({exc}); {self.rejected} rejected so far")

    def _stamped(self, topic, cdr):
        """(stamp_ns, cdr) of a serialized stamped message, None (rejected) if it holds no stamp."""
        try:
            return mc.leading_stamp_ns(cdr), cdr
        except mc.InputError as exc:
            self._reject(topic, exc)
            return None

    def _on_odom(self, cdr):
        self.odom = self._stamped(topics.ODOM, cdr) or self.odom
        self._draw()

    def _on_joints(self, cdr):
        self.joints = self._stamped(topics.JOINT_STATES, cdr) or self.joints
        self._draw()

    def _on_wrench(self, cdr):
        self.wrench_cdr = cdr

    def _on_contact(self, cdr):
        self.contact_cdr = cdr

    def _read_wrench_and_contact(self):
        """Deserialize and check the newest wrench and contact received since the last markers; a rejected
        one leaves the last valid value drawn."""
        if self.wrench_cdr is not None:
            try:
                self.wrench_S = mc.wrench_from_msg(deserialize_message(self.wrench_cdr, WrenchStamped))
            except mc.InputError as exc:
                self._reject(topics.WRENCH, exc)
            self.wrench_cdr = None
        if self.contact_cdr is not None:
            msg = deserialize_message(self.contact_cdr, ContactState)
            try:
                self.contact = (
                    mc.checked_vector(list(msg.tool_position_world), 3, "tool_position_world"),
                    mc.checked_vector(list(msg.wrench_world), 6, "wrench_world"),
                )
            except mc.InputError as exc:
                self._reject(topics.CONTACT_TRUE, exc)
            self.contact_cdr = None

    # ------------------------------------------------------------------ outputs
    def _draw(self):
        """Once odometry and joint states of one stamp are in: the transforms (and the markers) of that
        state, at the decimated rates: the first state of each period of sim time (k period <= t <
        (k + 1) period), so the drawn stamps are the grid k period whenever no state is missing."""
        if self.odom is None or self.joints is None or self.odom[0] != self.joints[0]:
            return
        ns = self.odom[0]
        if self.last_tf_ns is not None and ns // self.tf_period_ns <= self.last_tf_ns // self.tf_period_ns:
            return
        try:
            p_B_I, quat_IB, _ = mc.vehicle_from_odometry(deserialize_message(self.odom[1], Odometry))
            q_m, _ = mc.arm_from_joint_state(deserialize_message(self.joints[1], JointState))
        except mc.InputError as exc:
            self._reject(f"{topics.ODOM} / {topics.JOINT_STATES}", exc)
            return
        self.last_tf_ns = ns
        base = vehicle_transform(frames.FRAME_WORLD, self.tree.root, p_B_I, quat_IB, frames.R_FLU_FRD)
        moving = [base, *self.tree.joint_transforms(q_m)]
        self.pub_tf.publish(tf_message(moving, ns))
        period = self.marker_period_ns
        if self.last_marker_ns is not None and ns // period <= self.last_marker_ns // period:
            return
        self.last_marker_ns = ns
        self._read_wrench_and_contact()
        chain = [*moving, *self.tree.static_transforms()]
        tool = self.tree.lookup(chain, frames.FRAME_WORLD, frames.FRAME_TOOL)
        sensor = self.tree.lookup(chain, frames.FRAME_WORLD, frames.FRAME_SENSOR)
        p_contact_I, lambda_I = self.contact if self.contact is not None else (None, None)
        state = scene_state(
            self.task, ns * 1e-9, tool.p_C_P, sensor.R_PC, self.wrench_S, p_contact_I, lambda_I
        )
        if self.static_markers is None:
            self.static_markers = static_markers(self.task, frames.FRAME_WORLD)
        self.pub_markers.publish(scene_markers(self.task, state, frames.FRAME_WORLD, ns, self.static_markers))


def main(args=None):
    return run_node(ScenePublisher, HELP, args)


if __name__ == "__main__":
    raise SystemExit(main())
