"""numpy scene -> ROS messages: transforms (tf2_msgs/TFMessage) and markers (visualization_msgs/MarkerArray).

No rclpy node here: the functions only build message objects, so they are tested without a graph.
Stamps are integer nanoseconds (sim time of the state drawn; 0 for the static transforms).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, TransformStamped
from tf2_msgs.msg import TFMessage
from visualization_msgs.msg import Marker, MarkerArray

from .kinematic_tree import quaternion_from_rotation
from .scene_geometry import SceneState, TaskScene

# (r, g, b, a) per marker namespace [ours]
COLORS = {
    "wall": (0.6, 0.6, 0.55, 0.45),
    "desired_path": (0.1, 0.8, 0.9, 1.0),
    "desired_point": (0.9, 0.2, 0.9, 1.0),
    "position_bounds": (1.0, 0.85, 0.1, 1.0),
    "force_measured": (0.9, 0.15, 0.1, 1.0),
    "force_true": (0.1, 0.8, 0.2, 1.0),
}
LINE_WIDTH = 0.004  # m
POINT_DIAMETER = 0.02  # m
ARROW_SHAFT, ARROW_HEAD, ARROW_HEAD_LENGTH = 0.01, 0.02, 0.03  # m


def fill_stamp(stamp, ns: int):
    stamp.sec, stamp.nanosec = int(ns) // 1_000_000_000, int(ns) % 1_000_000_000


def transform_stamped(transform, stamp_ns: int) -> TransformStamped:
    msg = TransformStamped()
    fill_stamp(msg.header.stamp, stamp_ns)
    msg.header.frame_id, msg.child_frame_id = transform.parent, transform.child
    t, r = msg.transform.translation, msg.transform.rotation
    t.x, t.y, t.z = (float(v) for v in transform.p_C_P)
    r.x, r.y, r.z, r.w = (float(v) for v in quaternion_from_rotation(transform.R_PC))
    return msg


def tf_message(transforms, stamp_ns: int) -> TFMessage:
    return TFMessage(transforms=[transform_stamped(t, stamp_ns) for t in transforms])


def _marker(ns, kind, frame, stamp_ns) -> Marker:
    m = Marker()
    fill_stamp(m.header.stamp, stamp_ns)
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = ns, 0, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    m.color.r, m.color.g, m.color.b, m.color.a = COLORS[ns]
    return m


def _points(array):
    return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in np.asarray(array, float)]


def static_markers(task: TaskScene, frame: str) -> tuple:
    """(wall, desired path): what does not change during a run, built once per run (the path has one point
    per path_step of the whole run); scene_markers restamps them."""
    wall = _marker("wall", Marker.CUBE, frame, 0)
    p, o = wall.pose.position, wall.pose.orientation
    p.x, p.y, p.z = (float(v) for v in task.wall.centre_I)
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion_from_rotation(task.wall.R_IX))
    wall.scale.x, wall.scale.y, wall.scale.z = (float(v) for v in task.wall.size)
    path = _marker("desired_path", Marker.LINE_STRIP, frame, 0)
    path.scale.x = LINE_WIDTH
    path.points = _points(task.path_I)
    return wall, path


def scene_markers(task: TaskScene, state: SceneState, frame: str, stamp_ns: int, static=None) -> MarkerArray:
    """The wall, the desired path and point, the position-bound box and the two force arrows (those
    without a sample yet are left out), all in `frame` (world_ned). static: static_markers(task, frame) of
    an earlier call, reused (restamped) instead of built again."""
    wall, path = static_markers(task, frame) if static is None else static
    fill_stamp(wall.header.stamp, stamp_ns)
    fill_stamp(path.header.stamp, stamp_ns)
    bounds = _marker("position_bounds", Marker.LINE_STRIP, frame, stamp_ns)
    bounds.scale.x = LINE_WIDTH
    bounds.points = _points(state.bounds_I)
    point = _marker("desired_point", Marker.SPHERE, frame, stamp_ns)
    point.pose.position.x, point.pose.position.y, point.pose.position.z = (float(v) for v in state.desired_I)
    point.scale.x = point.scale.y = point.scale.z = POINT_DIAMETER
    markers = [wall, path, bounds, point]
    for ns, arrow in (("force_measured", state.force_measured_I), ("force_true", state.force_true_I)):
        if arrow is None:
            continue
        m = _marker(ns, Marker.ARROW, frame, stamp_ns)
        m.points = _points(arrow)
        m.scale.x, m.scale.y, m.scale.z = ARROW_SHAFT, ARROW_HEAD, ARROW_HEAD_LENGTH
        markers.append(m)
    return MarkerArray(markers=markers)
