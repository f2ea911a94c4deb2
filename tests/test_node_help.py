"""Each node's --help is generated from the one parameter declaration it uses: every declared
parameter appears with its type, default and description, and the executable prints that text."""

import importlib
import subprocess

import pytest

from uvms_bringup.run_graph import executable

NODES = [
    ("uvms_sim", "simulator", "uvms_sim.simulator_node"),
    ("uvms_cbf_control", "kinematic_cbf", "uvms_cbf_control.kinematic_cbf_node"),
    ("uvms_cbf_control", "dynamic_cbf", "uvms_cbf_control.dynamic_cbf_node"),
    ("uvms_bringup", "recorder", "uvms_bringup.recorder_node"),
    ("uvms_viz", "scene_publisher", "uvms_viz.scene_publisher_node"),
    ("uvms_bringup", "foxglove_bridge", "uvms_bringup.foxglove_bridge"),
]


@pytest.mark.parametrize("package,exe,module_name", NODES)
def test_help_lists_every_declared_parameter(package, exe, module_name):
    module = importlib.import_module(module_name)
    params = module.PARAMETERS
    assert params, module_name
    for p in params:
        line = next((ln for ln in module.HELP.splitlines() if ln.strip().startswith(f"{p.name} (")), None)
        assert line is not None, f"{p.name} missing from {exe} --help"
        assert p.type_name in line
        assert p.description in module.HELP


@pytest.mark.parametrize("package,exe,module_name", NODES)
def test_executable_prints_the_generated_help(package, exe, module_name, ros_env):
    module = importlib.import_module(module_name)
    r = subprocess.run(
        [executable(package, exe), "--help"], env=ros_env, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout == module.HELP + "\n"
