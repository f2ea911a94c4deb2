"""The package graph points down: model and messages at the bottom, the scenario above the model, the
shared ROS plumbing above those, simulator and controller beside each other, tools on top.

Checked on the source (every .py file of each package, tests included): what a package imports from
the project's packages, that its package.xml declares exactly those, and that no module imports a
private (underscore) name from another module.
"""

import ast
import xml.etree.ElementTree as ET

import pytest
from testenv import REPO_ROOT

SRC = REPO_ROOT / "ros2_ws" / "src"

# package -> the project packages it may import (its allowed arrows, all pointing down)
ALLOWED = {
    "uvms_msgs": set(),
    "uvms_model": set(),
    "uvms_scenario": {"uvms_model"},
    "uvms_ros_common": {"uvms_msgs", "uvms_model", "uvms_scenario"},
    "uvms_sim": {"uvms_msgs", "uvms_model", "uvms_scenario", "uvms_ros_common"},
    "uvms_cbf_control": {"uvms_msgs", "uvms_model", "uvms_scenario", "uvms_ros_common"},
    "uvms_bringup": {"uvms_msgs", "uvms_model", "uvms_scenario", "uvms_ros_common", "uvms_cbf_control"},
}
PROJECT = set(ALLOWED)
# runtime dependencies that are not Python imports
INDIRECT = {
    "uvms_bringup": {"uvms_sim"},  # run_graph starts the simulator executable (ament index)
    "uvms_ros_common": {"uvms_msgs"},  # topics.message_class imports message modules by name
}


def _imports(path):
    """(module, names) of every import statement in a file (absolute imports only)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, ()
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module, tuple(a.name for a in node.names)


def project_imports(package, src=SRC):
    used = {}
    for path in sorted((src / package).rglob("*.py")):
        for module, _ in _imports(path):
            root = module.split(".")[0]
            if root in PROJECT and root != package:
                used.setdefault(root, set()).add(str(path.relative_to(src)))
    return used


def declared_dependencies(package):
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {e.text for tag in ("depend", "exec_depend", "build_depend") for e in root.iter(tag)} & PROJECT


def test_every_package_is_in_the_table():
    on_disk = {p.name for p in SRC.iterdir() if (p / "package.xml").is_file()}
    assert on_disk == PROJECT


@pytest.mark.parametrize("package", sorted(PROJECT))
def test_imports_point_down(package):
    used = project_imports(package)
    wrong = {dep: files for dep, files in used.items() if dep not in ALLOWED[package]}
    assert not wrong, f"{package} must not import {sorted(wrong)}: {wrong}"


def test_simulator_knows_no_controller():
    assert "uvms_cbf_control" not in project_imports("uvms_sim")
    assert "uvms_cbf_control" not in declared_dependencies("uvms_sim")


@pytest.mark.parametrize("package", sorted(PROJECT - {"uvms_msgs"}))
def test_package_xml_declares_exactly_the_project_imports(package):
    used = set(project_imports(package))
    runtime = {p for p, files in project_imports(package).items() if any("/test/" not in f for f in files)}
    declared = declared_dependencies(package)
    assert runtime <= declared, f"{package}: imported but not declared: {sorted(runtime - declared)}"
    extra = declared - used - INDIRECT.get(package, set())
    assert not extra, f"{package}: declared but never imported: {sorted(extra)}"


def test_no_private_names_imported_across_modules():
    offenders = []
    for path in sorted(SRC.rglob("*.py")):
        if any(part in ("build", "install", "log") for part in path.parts):
            continue
        for module, names in _imports(path):
            if module.split(".")[0] in PROJECT:
                offenders += [f"{path.relative_to(SRC)}: {module}.{n}" for n in names if n.startswith("_")]
    for path in sorted((REPO_ROOT / "tests").rglob("*.py")) + sorted((REPO_ROOT / "bench").rglob("*.py")):
        for module, names in _imports(path):
            if module.split(".")[0] in PROJECT:
                offenders += [
                    f"{path.relative_to(REPO_ROOT)}: {module}.{n}" for n in names if n.startswith("_")
                ]
    assert not offenders, offenders


def test_the_check_can_fail(tmp_path):
    """A reverse arrow written into a package is found."""
    (tmp_path / "uvms_sim" / "uvms_sim").mkdir(parents=True)
    (tmp_path / "uvms_sim" / "uvms_sim" / "bad.py").write_text(
        "from uvms_cbf_control.core import ControllerCore\n"
    )
    assert "uvms_cbf_control" in project_imports("uvms_sim", tmp_path)
