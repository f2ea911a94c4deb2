"""Kinematics: J vs finite differences of FK (vehicle DOFs included), SE(3) update, tool frame choice."""

import numpy as np
from uvms_model_testutil import random_config


def _log_SO3(R):
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if th < 1e-9:
        return 0.5 * w
    return th / (2.0 * np.sin(th)) * w


def test_jacobian_matches_fd(model):
    """Column k of J equals the central FD of (p_e_I, log(R_IE)) along q (+) h e_k, h = 1e-6;
    tolerance 1e-7 abs (FD truncation ~h^2 ~1e-12, roundoff ~1e-16/h ~1e-10)."""
    rng = np.random.default_rng(10)
    h = 1e-6
    for _ in range(20):
        q = random_config(rng)
        J = model.jacobian(q)
        p0, R0 = model.forward_kinematics(q)
        Jfd = np.zeros((6, 10))
        for k in range(10):
            e = np.zeros(10)
            e[k] = 1.0
            pp, Rp = model.forward_kinematics(model.integrate_configuration(q, e, h))
            pm, Rm = model.forward_kinematics(model.integrate_configuration(q, e, -h))
            Jfd[:3, k] = (pp - pm) / (2 * h)
            Jfd[3:, k] = (_log_SO3(Rp @ R0.T) - _log_SO3(Rm @ R0.T)) / (2 * h)
        assert np.allclose(J, Jfd, atol=1e-7, rtol=0)
        t = model.terms(q, np.zeros(10))
        assert np.allclose(t.J, J, atol=1e-14)
        assert np.allclose(t.p_e_I, p0) and np.allclose(t.R_IE, R0)


def test_integrate_body_twist(model):
    """Pure vehicle body twist: position rate = R_IB nu_lin, attitude update R(t) = R0 exp(omega t);
    quaternion unit norm to 1e-12. Checked against a closed form for constant twist with omega || v."""
    q = model.neutral()
    z = np.zeros(10)
    z[0] = 0.3  # surge
    z[3] = 0.2  # roll rate about the same axis -> screw motion along x
    q1 = model.integrate_configuration(q, z, 2.0)
    assert np.allclose(q1[:3], [0.6, 0.0, 0.0], atol=1e-12)
    ang = 0.4
    assert np.allclose(q1[3:7], [np.sin(ang / 2), 0, 0, np.cos(ang / 2)], atol=1e-12)
    assert abs(np.linalg.norm(q1[3:7]) - 1.0) < 1e-12
    # body-frame meaning: after a yaw of 90 deg, surge moves along +y of {I}
    q = model.neutral()
    q[3:7] = [0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    z = np.zeros(10)
    z[0] = 1.0
    q1 = model.integrate_configuration(q, z, 0.1)
    assert np.allclose(q1[:3], [0.0, 0.1, 0.0], atol=1e-12)


def test_tool_frame_nominal_posture(params, model):
    """Documented choice: at the nominal arm posture R_BE = I (tool x forward) to 1e-9, tip in front of
    the vehicle (x_B > 0.4 m), and x_E is the direction from the wrist (sensor) to the tip."""
    q = model.neutral()
    q[7:] = params.tool.nominal_q_m
    p, R = model.forward_kinematics(q)
    assert np.allclose(R, np.eye(3), atol=1e-9)
    assert p[0] > 0.4
    pS, RS = model.sensor_pose(q)
    assert np.allclose(p - pS, params.tool.sensor_offset * R[:, 0], atol=1e-12)
    assert np.allclose(RS, R)


def test_one_pass_poses_equal_the_separate_calls(model):
    """tool_pose_and_jacobian and tool_and_sensor_pose (one kinematics pass each) return bitwise what
    forward_kinematics, jacobian and sensor_pose return."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = random_config(rng)
        p, R = model.forward_kinematics(q)
        J = model.jacobian(q)
        pS, RS = model.sensor_pose(q)
        p1, R1, J1 = model.tool_pose_and_jacobian(q)
        p2, R2, pS2, RS2 = model.tool_and_sensor_pose(q)
        for a, b in ((p, p1), (R, R1), (J, J1), (p, p2), (R, R2), (pS, pS2), (RS, RS2)):
            assert np.array_equal(a, b)
