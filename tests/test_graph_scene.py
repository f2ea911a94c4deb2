"""The scene through the whole tool chain (run_graph -> bag): run_graph starts the scene publisher by
default and the recorder records what Foxglove's 3D panel needs to replay the run: /robot_description
(the installed URDF, latched), /tf_static (the URDF's fixed joints, latched), /tf (the floating base and
the arm joints at the simulator's joint states: the chain to the tool lands on the true tool position)
and the scene markers. Lockstep, 2 s of sim time."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from graph_harness import read_bag, stamp
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import Reader

from uvms_model import frames
from uvms_ros_common import topics
from uvms_scenario.robot_description import installed_urdf_path
from uvms_viz.kinematic_tree import KinematicTree, Transform, rotation_from_quaternion

DURATION_S = 2.0


def _transform(ts):
    t, r = ts.transform.translation, ts.transform.rotation
    return Transform(
        ts.header.frame_id,
        ts.child_frame_id,
        rotation_from_quaternion([r.x, r.y, r.z, r.w]),
        np.array([t.x, t.y, t.z]),
    )


@pytest.fixture(scope="module")
def scene_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("scene_graph")
    cmd = [
        sys.executable,
        "-m",
        "uvms_bringup.run_graph",
        "--scenario",
        "paper",
        "--duration",
        str(DURATION_S),
        "--output-dir",
        str(out),
        "--bag-name",
        "bag",
        "--quiet",
        "--lockstep",
        "--sim-param",
        "lockstep_timeout:=5.0",
    ]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert run.returncode == 0, run.stdout + run.stderr
    with Reader(out / "bag") as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
    return read_bag(out / "bag"), qos


def test_robot_description_is_the_installed_urdf_latched(scene_run):
    data, qos = scene_run
    descriptions = [m.data for _, m in data[topics.absolute(topics.ROBOT_DESCRIPTION)]]
    assert descriptions == [installed_urdf_path().read_text()]
    for topic in (topics.ROBOT_DESCRIPTION, topics.TF_STATIC):
        assert [q.durability for q in qos[topic]] == [QosDurability.TRANSIENT_LOCAL], topic


def test_tf_static_holds_the_fixed_frames(scene_run):
    data, _ = scene_run
    (message,) = [m for _, m in data[topics.absolute(topics.TF_STATIC)]]
    pairs = {(t.header.frame_id, t.child_frame_id) for t in message.transforms}
    assert pairs == {
        (frames.FRAME_WORLD_ENU, frames.FRAME_WORLD),
        (frames.FRAME_BASE_FLU, frames.FRAME_BODY),
        (frames.FRAME_BODY, frames.FRAME_ARM_BASE),
        ("link4_wrist_jaw", frames.FRAME_TOOL),
        ("link4_wrist_jaw", frames.FRAME_SENSOR),
    }


def test_tf_follows_the_joint_states_to_the_true_tool_position(scene_run):
    data, _ = scene_run
    tree = KinematicTree.from_urdf(installed_urdf_path().read_text())
    joint_names = {tuple(m.name) for _, m in data[topics.absolute(topics.JOINT_STATES)]}
    assert joint_names == {tree.joint_names}  # the simulator's JointState names are the URDF's joints
    tf = [m for _, m in data[topics.absolute(topics.TF)]]
    tf_ms = [int(round(stamp(m.transforms[0].header.stamp) * 1e3)) for m in tf]
    assert len(tf) >= 0.9 * DURATION_S * 50  # 50 Hz of sim time: the 20 ms grid of the states
    assert len(set(k // 20 for k in tf_ms)) == len(tf_ms) and tf_ms == sorted(
        tf_ms
    )  # one per 20 ms period, in order
    children = {j.child for j in tree.moving_joints}
    for message in tf:
        assert {t.child_frame_id for t in message.transforms} == {frames.FRAME_BASE_FLU, *children}
    (static,) = [m for _, m in data[topics.absolute(topics.TF_STATIC)]]
    statics = [_transform(t) for t in static.transforms]
    truth = {
        int(round(stamp(m.header.stamp) * 1e3)): m for _, m in data[topics.absolute(topics.CONTACT_TRUE)]
    }
    odom = {int(round(stamp(m.header.stamp) * 1e3)): m for _, m in data[topics.absolute(topics.ODOM)]}
    checked = 0
    for message in tf[:: max(1, len(tf) // 20)]:
        ms = int(round(stamp(message.transforms[0].header.stamp) * 1e3))
        chain = [_transform(t) for t in message.transforms] + statics
        tool = tree.lookup(chain, frames.FRAME_WORLD, frames.FRAME_TOOL)
        assert np.allclose(tool.p_C_P, truth[ms].tool_position_world, atol=1e-9), ms
        body = tree.lookup(chain, frames.FRAME_WORLD, frames.FRAME_BODY)
        o = odom[ms].pose.pose
        assert np.allclose(body.p_C_P, [o.position.x, o.position.y, o.position.z], atol=1e-12)
        quat = [o.orientation.x, o.orientation.y, o.orientation.z, o.orientation.w]
        assert np.allclose(body.R_PC, rotation_from_quaternion(quat), atol=1e-9)
        checked += 1
    assert checked >= 10


def test_scene_markers(scene_run):
    data, _ = scene_run
    arrays = [m for _, m in data[topics.absolute(topics.SCENE_MARKERS)]]
    assert len(arrays) >= 0.9 * DURATION_S * 10  # 10 Hz of sim time
    last = {m.ns: m for m in arrays[-1].markers}
    assert set(last) == {
        "wall",
        "desired_path",
        "desired_point",
        "position_bounds",
        "force_measured",
        "force_true",
    }
    assert all(m.header.frame_id == frames.FRAME_WORLD for m in arrays[-1].markers)
    truth = [m for _, m in data[topics.absolute(topics.CONTACT_TRUE)]]
    start = last["force_true"].points[0]
    assert (
        min(np.linalg.norm(np.subtract([start.x, start.y, start.z], m.tool_position_world)) for m in truth)
        < 1e-12
    )


def test_urdf_frames_are_the_message_frames():
    """The frames the simulator stamps its messages with are links of the URDF."""
    links = {link.get("name") for link in ET.fromstring(installed_urdf_path().read_text()).iter("link")}
    assert {frames.FRAME_BODY, frames.FRAME_SENSOR, frames.FRAME_TOOL} <= links
