"""The model layer takes the number of arm joints from the parameter file (n = the moving bodies; every
per-joint array and the DH table sized by it): arms of 3 and 6 joints, made from the default file by
removing a link or repeating two, build a model of nq = 7 + n, nv = 6 + n whose rigid-body inertia,
bias forces and tool pose equal the independent numpy oracle's (rnea_oracle), whose generated URDF has n
revolute joints and equals the model in MuJoCo, and whose forward dynamics are finite; a per-joint array
of the wrong length is a one-line error naming the field."""

import copy
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from test_urdf_mujoco import largest_differences
from uvms_model_testutil import random_config

from uvms_model.model import UVMSModel
from uvms_model.model_params import ModelParamsError, default_params_path, load_model_params, params_from_dict
from uvms_model.rnea_oracle import RigidBodyOracle
from uvms_model.urdf import JointLimits, generate_urdf

PER_JOINT = ("joint_armature", "joint_lower", "joint_upper", "effort_limit", "velocity_limit")


def _arm_with(keep):
    """The default parameter file's raw data with the arm's moving links `keep` (indices 1..4 of its
    bodies, repeats allowed): the bodies, their DH rows and per-joint values, in that order."""
    with open(default_params_path()) as f:
        raw = yaml.safe_load(f)
    arm, tool = raw["arm"], raw["tool"]
    out = copy.deepcopy(raw)
    out["arm"]["bodies"] = [arm["bodies"][0]] + [arm["bodies"][k] for k in keep]
    # DH row j-1 places joint j; the last row carries the wrist's d (the tool frame): keep the final rows
    out["arm"]["dh"] = [arm["dh"][k - 1] for k in keep] + [arm["dh"][-1]]
    for key in PER_JOINT:
        out["arm"][key] = [arm[key][k - 1] for k in keep]
    out["tool"]["nominal_q_m"] = [tool["nominal_q_m"][k - 1] for k in keep]
    return out


@pytest.mark.parametrize("keep", [(1, 2, 4), (1, 2, 3, 2, 3, 4)], ids=["3 joints", "6 joints"])
def test_an_arm_of_n_joints_matches_the_oracle_and_mujoco(keep):
    n = len(keep)
    params = params_from_dict(_arm_with(keep))
    assert params.arm.n_joints == n
    model = UVMSModel(params, added_mass=False)
    assert (model.nq, model.nv) == (7 + n, 6 + n)
    oracle = RigidBodyOracle(params, link_added_mass=False)
    rng = np.random.default_rng(2025)
    for _ in range(10):
        q, z = random_config(rng, n_joints=n), rng.normal(size=6 + n)
        assert np.allclose(model.mass_matrix(q), oracle.mass_matrix(q), atol=1e-10, rtol=0)
        t = model.terms(q, z, None)
        assert np.allclose(t.c, oracle.bias(q, z), atol=1e-10, rtol=0)
        p_o, R_o = oracle.tool_pose(q)
        assert np.allclose(t.p_e_I, p_o, atol=1e-12) and np.allclose(t.R_IE, R_o, atol=1e-12)
        assert t.J.shape == (6, 6 + n)
    limits = JointLimits(lower=[-3.0] * n, upper=[3.0] * n, effort=[9.0] * n, velocity=[0.5] * n)
    urdf = generate_urdf(params, limits)
    revolute = [j.get("name") for j in ET.fromstring(urdf).iter("joint") if j.get("type") == "revolute"]
    assert revolute == [f"joint_{k + 1}" for k in range(n)]
    worst_M, worst_p, worst_R = largest_differences(urdf, params, n=10)
    assert worst_M < 1e-10 and worst_p < 1e-10 and worst_R < 1e-10, (worst_M, worst_p, worst_R)
    full = UVMSModel(params)  # added mass, drag, restoring on
    q0 = full.neutral()
    q0[7:] = params.tool.nominal_q_m
    zeta_dot = full.forward_dynamics(
        q0, np.full(6 + n, 0.1), np.zeros(6 + n), v_current_I=np.array([0.1, 0, 0])
    )
    assert zeta_dot.shape == (6 + n,) and np.all(np.isfinite(zeta_dot))


def test_a_per_joint_array_of_the_wrong_length_is_a_one_line_error():
    with pytest.raises(ModelParamsError, match=r"arm\.effort_limit") as err:
        load_model_params(overrides={"arm": {"effort_limit": [9.0, 9.0, 9.0]}})  # 3 values, 4 joints
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="JointLimits: 3 joints, the arm has 4"):
        generate_urdf(load_model_params(), JointLimits([-1.0] * 3, [1.0] * 3, [1.0] * 3, [1.0] * 3))
