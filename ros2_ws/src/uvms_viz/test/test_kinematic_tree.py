"""The transforms of the robot description (what /tf and /tf_static carry) equal the model's forward
kinematics: world_ned -> tool is UVMSModel.forward_kinematics, world_ned -> ft_sensor its sensor_pose,
world_ned -> base_link_frd the vehicle pose; on random configurations, without ROS."""

import numpy as np
import pytest

from uvms_model import frames
from uvms_model.model import UVMSModel
from uvms_scenario.robot_description import nominal_params, robot_description
from uvms_scenario.scenario import load_scenario
from uvms_viz.kinematic_tree import (
    KinematicTree,
    quaternion_from_rotation,
    rotation_from_quaternion,
    vehicle_transform,
)


@pytest.fixture(scope="module")
def setup():
    scenario = load_scenario("paper")
    return KinematicTree.from_urdf(robot_description(scenario)), UVMSModel(nominal_params(scenario))


def _random_q(rng):
    q = np.zeros(11)
    q[:3] = rng.uniform(-2.0, 2.0, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(-np.pi, np.pi, 4)
    return q


def _all_transforms(tree, q):
    base = vehicle_transform(frames.FRAME_WORLD, tree.root, q[:3], q[3:7], frames.R_FLU_FRD)
    return [base, *tree.joint_transforms(q[7:]), *tree.static_transforms()]


def test_tree_of_the_description(setup):
    tree, _ = setup
    assert tree.root == frames.FRAME_BASE_FLU
    assert tree.joint_names == frames.JOINT_NAMES
    statics = {t.child for t in tree.static_transforms()}
    assert {frames.FRAME_BODY, frames.FRAME_ARM_BASE, frames.FRAME_TOOL, frames.FRAME_SENSOR} <= statics


def test_tool_and_sensor_frames_equal_the_model_forward_kinematics(setup):
    tree, model = setup
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = _random_q(rng)
        chain = _all_transforms(tree, q)
        tool = tree.lookup(chain, frames.FRAME_WORLD, frames.FRAME_TOOL)
        p_e_I, R_IE = model.forward_kinematics(q)
        assert np.allclose(tool.p_C_P, p_e_I, atol=1e-10)
        assert np.allclose(tool.R_PC, R_IE, atol=1e-10)
        sensor = tree.lookup(chain, frames.FRAME_WORLD, frames.FRAME_SENSOR)
        p_S_I, R_IS = model.sensor_pose(q)
        assert np.allclose(sensor.p_C_P, p_S_I, atol=1e-10)
        assert np.allclose(sensor.R_PC, R_IS, atol=1e-10)
        body = tree.lookup(chain, frames.FRAME_WORLD, frames.FRAME_BODY)
        assert np.allclose(body.p_C_P, q[:3], atol=1e-12)
        assert np.allclose(body.R_PC, rotation_from_quaternion(q[3:7]), atol=1e-12)


def test_quaternion_round_trip():
    rng = np.random.default_rng(4)
    for _ in range(200):
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        quat = -quat if quat[3] < 0 else quat
        R = rotation_from_quaternion(quat)
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0)
        assert np.allclose(quaternion_from_rotation(R), quat, atol=1e-12)
    for R in (np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])):
        assert np.allclose(rotation_from_quaternion(quaternion_from_rotation(R)), R, atol=1e-12)


def test_a_urdf_without_one_root_is_refused():
    two_roots = '<robot name="x"><link name="a"/><link name="b"/></robot>'
    with pytest.raises(ValueError, match="exactly one root"):
        KinematicTree.from_urdf(two_roots)
    with pytest.raises(ValueError, match="not supported"):
        KinematicTree.from_urdf(
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="prismatic">'
            '<parent link="a"/><child link="b"/></joint></robot>'
        )
