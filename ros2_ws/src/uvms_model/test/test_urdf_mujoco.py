"""The generated URDF against an independent rigid-body engine: MuJoCo (its own URDF parser and its own
composite-rigid-body algorithm; the project's model and test_urdf's check are built on Pinocchio) loads
the URDF with a free joint on base_link (FLU), and its joint-space inertia and tool pose equal
UVMSModel's with added mass off (the rigid bodies: what the URDF describes) at random configurations,
once MuJoCo's free-joint velocity (world-frame linear, body-frame angular, of base_link) is expressed in
the project's zeta (the FRD body twist of base_link_frd, then the joint rates). A URDF with one link's
mass 1 % off fails the same comparison."""

import re

import mujoco
import numpy as np
from uvms_model_testutil import random_config

from uvms_model.frames import R_FLU_FRD
from uvms_model.model import UVMSModel
from uvms_model.urdf import JointLimits, generate_urdf

LIMITS = JointLimits(lower=[-3.2] * 4, upper=[3.2] * 4, effort=[9.0] * 4, velocity=[0.5] * 4)
SEED = 2024  # fresh: not a seed of the Pinocchio check (test_urdf)


def _rotation(quat_xyzw):
    x, y, z, w = quat_xyzw
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _mujoco_model(urdf):
    spec = mujoco.MjSpec.from_string(urdf)
    spec.compiler.fusestatic = False  # keep the fixed-joint links (tool, ft_sensor) as bodies
    spec.worldbody.first_body().add_freejoint()  # base_link, the URDF's root
    return spec.compile()


def largest_differences(urdf, params, n=30):
    """max |M_mujoco - M_engine| (in zeta coordinates) and max tool position / rotation difference over n
    random configurations."""
    mj = _mujoco_model(urdf)
    data = mujoco.MjData(mj)
    engine = UVMSModel(params, added_mass=False)
    rng = np.random.default_rng(SEED)
    nv = engine.nv
    assert (mj.nq, mj.nv) == (engine.nq, nv)
    worst_M = worst_p = worst_R = 0.0
    for _ in range(n):
        q = random_config(rng, n_joints=engine.n_joints)
        R_I_flu = _rotation(q[3:7]) @ R_FLU_FRD.T  # base_link (FLU) in the world frame
        quat_wxyz = np.zeros(4)
        mujoco.mju_mat2Quat(quat_wxyz, R_I_flu.flatten())
        data.qpos[:3], data.qpos[3:7], data.qpos[7:] = q[:3], quat_wxyz, q[7:]
        mujoco.mj_forward(mj, data)
        M = np.zeros((nv, nv))
        mujoco.mj_fullM(mj, data, M)
        T = np.eye(nv)  # zeta -> MuJoCo's qvel: v_I = R_I_flu R_FLU_FRD v_B, omega_flu = R_FLU_FRD omega_B
        T[:3, :3] = R_I_flu @ R_FLU_FRD
        T[3:6, 3:6] = R_FLU_FRD
        worst_M = max(worst_M, np.abs(T.T @ M @ T - engine.mass_matrix(q)).max())
        p, R = engine.forward_kinematics(q)
        worst_p = max(worst_p, np.abs(data.body("tool").xpos - p).max())
        worst_R = max(worst_R, np.abs(data.body("tool").xmat.reshape(3, 3) - R).max())
    return worst_M, worst_p, worst_R


def test_mujoco_joint_space_inertia_and_tool_pose_equal_the_engines(params):
    worst_M, worst_p, worst_R = largest_differences(generate_urdf(params, LIMITS), params)
    # M's entries reach 14.8 kg (the vehicle's mass); measured: 7e-13 kg, 2e-12 m, 1e-11
    assert worst_M < 1e-10 and worst_p < 1e-10 and worst_R < 1e-10, (worst_M, worst_p, worst_R)


def test_the_comparison_fails_on_a_link_mass_one_percent_off(params):
    urdf = generate_urdf(params, LIMITS)
    link = re.search(
        r'<link name="link2_upper_arm">\s*<inertial>.*?<mass value="([0-9.eE+-]+)"/>', urdf, re.S
    )
    start, end = link.span(1)
    wrong = urdf[:start] + repr(float(link.group(1)) * 1.01) + urdf[end:]
    worst_M, _, _ = largest_differences(wrong, params, n=5)
    assert worst_M > 1e-4, worst_M
