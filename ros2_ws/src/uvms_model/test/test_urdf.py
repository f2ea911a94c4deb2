"""Generated URDF: loads in Pinocchio to the same rigid-body model as the engine; joint names, limits,
frames and visuals as documented in uvms_model.urdf."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from uvms_model_testutil import random_config

from uvms_model.frames import FRAME_BASE_FLU, FRAME_BODY, JOINT_NAMES, R_FLU_FRD
from uvms_model.model import UVMSModel
from uvms_model.urdf import JointLimits, generate_urdf, hull_box, link_names

LIMITS = JointLimits(
    lower=[-1.0, -0.5, -0.25, 0.1],
    upper=[1.0, 1.5, 1.25, 3.0],
    effort=[9.0, 8.0, 7.0, 6.0],
    velocity=[0.5] * 4,
)


def test_urdf_model_matches_engine(params):
    """URDF + free-flyer (on base_link, FLU) loaded by Pinocchio: M (1e-10) and tool pose (1e-12) equal
    UVMSModel with added mass off, on 20 random configurations, once the base pose and twist are
    expressed in base_link (a half turn about x from base_link_frd)."""
    urdf_model = pin.buildModelFromXML(generate_urdf(params, LIMITS), pin.JointModelFreeFlyer())
    data = urdf_model.createData()
    fid = urdf_model.getFrameId("tool")
    m = UVMSModel(params, added_mass=False)
    rng = np.random.default_rng(50)
    assert urdf_model.nq == 11 and urdf_model.nv == 10
    T = np.eye(10)  # zeta (FRD body twist) -> the free-flyer's FLU body twist
    T[:3, :3] = T[3:6, 3:6] = R_FLU_FRD
    for _ in range(20):
        q = random_config(rng)
        R_IB = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
        q_flu = q.copy()
        q_flu[3:7] = pin.Quaternion(R_IB @ R_FLU_FRD).coeffs()  # x, y, z, w
        M = pin.crba(urdf_model, data, q_flu)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.allclose(T.T @ M @ T, m.mass_matrix(q), atol=1e-10)
        pin.framesForwardKinematics(urdf_model, data, q_flu)
        p, R = m.forward_kinematics(q)
        assert np.allclose(data.oMf[fid].translation, p, atol=1e-12)
        assert np.allclose(data.oMf[fid].rotation, R, atol=1e-12)


def test_joints_carry_the_names_and_limits_given(params):
    root = ET.fromstring(generate_urdf(params, LIMITS))
    revolute = [j for j in root.iter("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in revolute] == list(JOINT_NAMES)
    assert [j.find("child").get("link") for j in revolute] == list(link_names(params))
    for k, j in enumerate(revolute):
        lim = j.find("limit")
        got = [float(lim.get(a)) for a in ("lower", "upper", "effort", "velocity")]
        assert got == [LIMITS.lower[k], LIMITS.upper[k], LIMITS.effort[k], LIMITS.velocity[k]]


def test_frames_and_visuals(params):
    root = ET.fromstring(generate_urdf(params, LIMITS))
    children = {j.find("child").get("link") for j in root.iter("joint")}
    links = {link.get("name"): link for link in root.iter("link")}
    assert set(links) - children == {FRAME_BASE_FLU}  # the one root
    body = next(j for j in root.iter("joint") if j.find("child").get("link") == FRAME_BODY)
    assert body.get("type") == "fixed" and body.find("parent").get("link") == FRAME_BASE_FLU
    assert [float(x) for x in body.find("origin").get("rpy").split()] == pytest.approx([np.pi, 0.0, 0.0])
    size, centre = hull_box(params)
    box = links[FRAME_BODY].find("visual/geometry/box")
    assert [float(x) for x in box.get("size").split()] == pytest.approx(size.tolist())
    assert np.prod(size) == pytest.approx(params.vehicle.volume)  # the hull holds the displaced volume
    for k, name in enumerate(link_names(params)):
        cyl = links[name].find("visual/geometry/cylinder")
        r, length = float(cyl.get("radius")), float(cyl.get("length"))
        assert np.pi * r * r * length == pytest.approx(params.arm.bodies[k + 1].volume, rel=1e-4)
    assert links["tool"].find("visual/geometry/sphere") is not None
    assert links["ft_sensor"].find("visual/geometry/cylinder") is not None


def test_limits_are_validated():
    with pytest.raises(ValueError, match="lower"):
        JointLimits(lower=[1.0] * 4, upper=[0.0] * 4, effort=[1.0] * 4, velocity=[1.0] * 4)
    with pytest.raises(ValueError, match="JointLimits.upper: expected 3"):  # the four arrays alike
        JointLimits(lower=[0.0] * 3, upper=[1.0] * 4, effort=[1.0] * 3, velocity=[1.0] * 3)
    with pytest.raises(ValueError, match="one or more"):
        JointLimits(lower=[], upper=[], effort=[], velocity=[])
    # the number of joints is the arm's (generate_urdf checks it: test_arm_of_any_length.py)
    assert JointLimits(
        lower=[0.0] * 3, upper=[1.0] * 3, effort=[1.0] * 3, velocity=[1.0] * 3
    ).lower.shape == (3,)
