"""The robot description is right: the committed and installed URDF is what
uvms_scenario.robot_description generates; its arm joints are named as the simulator's JointState names
them (the list the simulator takes, uvms_ros_common.msg_conversions.JOINT_NAMES; test_graph_scene.py checks
the recorded JointState names too), with the limits of the scenario and parameter YAML files (read here
with plain yaml, not through the loaders)."""

import xml.etree.ElementTree as ET

import yaml
from testenv import REPO_ROOT, SCENARIO_DIR

from uvms_model.model_params import default_params_path
from uvms_ros_common.msg_conversions import JOINT_NAMES
from uvms_scenario.robot_description import (
    DEFAULT_SCENARIO,
    URDF_FILE,
    installed_urdf_path,
    robot_description,
)
from uvms_scenario.scenario import load_scenario

COMMITTED = REPO_ROOT / "ros2_ws" / "src" / "uvms_scenario" / "urdf" / URDF_FILE


def test_committed_and_installed_urdf_equal_the_generated_one():
    generated = robot_description(load_scenario(DEFAULT_SCENARIO))
    assert COMMITTED.read_text() == generated, "regenerate: python -m uvms_scenario.robot_description " + str(
        COMMITTED.relative_to(REPO_ROOT)
    )
    assert installed_urdf_path().read_text() == generated, "installed file is stale: make build"


def test_joint_names_are_the_joint_state_names_and_limits_the_yaml_ones():
    root = ET.fromstring(COMMITTED.read_text())
    revolute = [j for j in root.iter("joint") if j.get("type") == "revolute"]
    assert tuple(j.get("name") for j in revolute) == JOINT_NAMES
    raw = yaml.safe_load((SCENARIO_DIR / f"{DEFAULT_SCENARIO}.yaml").read_text())
    model = yaml.safe_load(open(default_params_path()).read())
    for k, joint in enumerate(revolute):
        lim = joint.find("limit")
        assert float(lim.get("lower")) == raw["kinematic"]["joint_min"][k]
        assert float(lim.get("upper")) == raw["kinematic"]["joint_max"][k]
        assert float(lim.get("effort")) == raw["dynamic"]["joint_effort_max"]
        assert float(lim.get("velocity")) == model["arm"]["velocity_limit"][k]
