"""The robot description (URDF) of a scenario run: the nominal model parameters' kinematics, inertia and
visuals (uvms_model.urdf) with the joint limits the run enforces.

Limits: position kinematic.joint_min / joint_max (the window the kinematic layer's hard joint-limit rows
keep, derivation note D25, in the model's joint convention), effort dynamic.joint_effort_max (the torque
QP's actuator rows), velocity the parameter file's arm.velocity_limit (the scenario has none). The
parameter file's arm.joint_lower/upper are vendor SDK ranges in another joint zero and are not used.

The default scenario's description is committed as urdf/uvms.urdf and installed to
share/uvms_scenario/urdf/uvms.urdf (a test keeps the file equal to what this module generates);
regenerate it with

    python -m uvms_scenario.robot_description ros2_ws/src/uvms_scenario/urdf/uvms.urdf
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from uvms_model.frames import JOINT_NAMES
from uvms_model.model_params import ModelParams
from uvms_model.urdf import JointLimits, generate_urdf

from .assembly import model_params
from .scenario import Scenario, load_scenario

DEFAULT_SCENARIO = "paper"  # the scenario of the installed urdf/uvms.urdf
URDF_FILE = "uvms.urdf"


def nominal_params(scenario: Scenario) -> ModelParams:
    """The controller's (nominal) model parameters of the scenario: what the description shows."""
    return model_params(scenario.plant.nominal_params_file, scenario.plant.nominal_overrides)


def joint_limits(scenario: Scenario, params: ModelParams) -> JointLimits:
    k = scenario.kinematic
    return JointLimits(
        lower=k.joint_min,
        upper=k.joint_max,
        effort=np.full(len(JOINT_NAMES), float(scenario.dynamic.joint_effort_max)),
        velocity=params.arm.velocity_limit,
    )


def robot_description(scenario: Scenario) -> str:
    """URDF text of the scenario's robot (nominal parameters, the scenario's joint limits)."""
    params = nominal_params(scenario)
    return generate_urdf(params, joint_limits(scenario, params))


def installed_urdf_path() -> Path:
    """share/uvms_scenario/urdf/uvms.urdf of the installed package (ament index)."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("uvms_scenario")) / "urdf" / URDF_FILE


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    text = robot_description(load_scenario(DEFAULT_SCENARIO))
    if argv:
        Path(argv[0]).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
