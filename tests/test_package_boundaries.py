"""The package graph points down: model and messages at the bottom, the scenario above the model, the
shared ROS plumbing above those, simulator and controller beside each other, tools on top: the analysis
of a run, the headless loop above it, the campaigns above both, the graph's bringup beside them (it may use
the analysis for run_graph --analyze and its bag I/O, not the other way round).

The analysis and the campaigns are free of rclpy (RCLPY_FREE): no module of theirs, nor any project
module they reach, imports it, and importing all of their modules leaves it unloaded.

Checked on the source (every .py file of each package, tests included): what a package imports from
the project's packages, that its package.xml declares exactly those, and that no module imports a
private (underscore) name from another module.

Third-party imports too: the top-level module of every import statement outside the standard library
(sys.stdlib_module_names) is mapped to its rosdep key by THIRD_PARTY_KEYS; a package's runtime code
(not setup.py, not test/) must have each key as a depend/exec_depend, its tests as one of those or a
test_depend, and every third-party key it declares must be used (imported, or in INDIRECT_KEYS).
"""

import ast
import pathlib
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest
from testenv import REPO_ROOT

from uvms_ros_common.topics import PROJECT_TOPICS, SCENE_TOPICS

SRC = REPO_ROOT / "ros2_ws" / "src"

# package -> the project packages it may import (its allowed arrows, all pointing down)
BELOW_TOOLS = {"uvms_msgs", "uvms_model", "uvms_scenario", "uvms_ros_common", "uvms_cbf_control"}
ALLOWED = {
    "uvms_msgs": set(),
    "uvms_model": set(),
    "uvms_scenario": {"uvms_model"},
    "uvms_ros_common": {"uvms_msgs", "uvms_model", "uvms_scenario"},
    "uvms_sim": {"uvms_msgs", "uvms_model", "uvms_scenario", "uvms_ros_common"},
    "uvms_cbf_control": {"uvms_msgs", "uvms_model", "uvms_scenario", "uvms_ros_common"},
    "uvms_viz": {"uvms_msgs", "uvms_model", "uvms_scenario", "uvms_ros_common"},
    # the tools: the analysis of a run, the headless loop above it, the campaigns above both
    "uvms_analysis": BELOW_TOOLS,
    "uvms_headless": BELOW_TOOLS | {"uvms_analysis"},
    "uvms_campaign": BELOW_TOOLS | {"uvms_analysis", "uvms_headless"},
    # run_graph --analyze; the recorder, the bridge and replay read and write bags with uvms_analysis.bagio
    "uvms_bringup": BELOW_TOOLS | {"uvms_analysis"},
}
PROJECT = set(ALLOWED)
# runtime dependencies that are not Python imports
INDIRECT = {
    # run_graph and the launch file start their executables (ament index); composed builds their node
    # classes by name
    "uvms_bringup": {"uvms_sim", "uvms_viz", "uvms_cbf_control"},
    "uvms_ros_common": {"uvms_msgs"},  # topics.message_class imports message modules by name
    "uvms_analysis": {"uvms_msgs"},  # bagio reads the message definitions from uvms_msgs' share directory
}
# the repository's shared test helpers (tests/helpers, on pytest's pythonpath): neither a project
# package nor third-party
TEST_HELPERS = {p.stem for p in (REPO_ROOT / "tests" / "helpers").glob("*.py")}


# Top-level module of an import -> the rosdep key a package.xml declares for it (checked against
# ros/rosdistro rosdep/*.yaml and jazzy/distribution.yaml: all but four resolve on a full Jazzy install).
# A third-party module missing here fails the test: add its key here and to the package.xml.
THIRD_PARTY_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",  # PyYAML
    "matplotlib": "python3-matplotlib",
    "pytest": "python3-pytest",
    "rosbags": "python3-rosbags-pip",  # rosdistro's key (pip: rosbags)
    # no rosdistro key for these four: named by rosdistro's conventions (the Debian package's name where
    # Debian packages it, NAME-pip where only PyPI has it); see the comments in the package.xml files
    "osqp": "python3-osqp-pip",
    "distributed": "python3-distributed",  # dask.distributed
    "dask": "python3-dask",
    "foxglove": "python3-foxglove-sdk-pip",  # PyPI: foxglove-sdk (the bridge's WebSocket server)
    "pinocchio": "pinocchio",  # a ROS 2 Jazzy package (PyPI: pin)
    "hypothesis": "python3-hypothesis",  # property tests
    "mujoco": "python3-mujoco-pip",  # PyPI: mujoco (the independent engine of uvms_model's URDF test)
    # ROS 2 packages: module name = package name = key
    **{
        name: name
        for name in (
            "rclpy",
            "ament_index_python",
            "rcl_interfaces",
            "builtin_interfaces",
            "std_msgs",
            "geometry_msgs",
            "nav_msgs",
            "sensor_msgs",
            "rosgraph_msgs",
            "visualization_msgs",
            "tf2_msgs",  # on a full install the real one; here vendor/tf2_msgs (docs/ros2.md)
            "launch",  # uvms_bringup/launch/*.launch.py (full installs)
            "launch_ros",
            "diagnostic_msgs",
        )
    },
}
# Third-party keys a package needs that no import statement names
INDIRECT_KEYS = {
    "uvms_bringup": {"uvms_viz"},  # scene_publisher, started by run_graph and the launch file
    "uvms_ros_common": {
        "builtin_interfaces",  # msg_conversions reads builtin_interfaces/Time stamps
        # topics.message_class imports the message modules of the topic tables by name (the recorder
        # records both)
        *(type_name.split("/")[0] for type_name in (*PROJECT_TOPICS.values(), *SCENE_TOPICS.values())),
    }
    - PROJECT,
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


def declared_keys(package, tags=("depend", "exec_depend"), src=SRC):
    root = ET.parse(src / package / "package.xml").getroot()
    return {e.text.strip() for tag in tags for e in root.iter(tag)}


def third_party_imports(package, src=SRC):
    """{'runtime' | 'test': {top-level module: [files]}} of the imports that are neither the standard
    library, nor a project package, nor a module of the package's own test directory."""
    out = {"runtime": {}, "test": {}}
    pkg_dir = src / package
    local = {p.stem for p in pkg_dir.rglob("*.py") if "test" in p.relative_to(pkg_dir).parts[:-1]}
    for path in sorted(pkg_dir.rglob("*.py")):
        rel = path.relative_to(pkg_dir)
        if rel.parts == ("setup.py",):
            continue  # build time (setuptools), not what the package needs to run
        kind = "test" if rel.parts[0] == "test" else "runtime"
        for module, _ in _imports(path):
            root = module.split(".")[0]
            if root in sys.stdlib_module_names or root in PROJECT or root in local or root in TEST_HELPERS:
                continue
            out[kind].setdefault(root, []).append(str(path.relative_to(src)))
    return out


def undeclared_third_party(package, src=SRC):
    """Messages for each third-party import without its rosdep key in the package.xml (empty: fine)."""
    found = third_party_imports(package, src)
    problems = []
    for kind, tags in (
        ("runtime", ("depend", "exec_depend")),
        ("test", ("depend", "exec_depend", "test_depend")),
    ):
        keys = declared_keys(package, tags, src)
        for module, files in sorted(found[kind].items()):
            if kind == "test" and module in found["runtime"]:
                continue  # judged (and reported) as a runtime import
            key = THIRD_PARTY_KEYS.get(module)
            if key is None:
                problems.append(f"{module} ({files[0]}): no rosdep key known; add it to THIRD_PARTY_KEYS")
            elif key not in keys:
                tag = "exec_depend" if kind == "runtime" else "test_depend"
                problems.append(f"{module} ({files[0]}): <{tag}>{key}</{tag}> missing")
    return problems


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


def test_scene_publisher_knows_no_controller():
    assert "uvms_cbf_control" not in project_imports("uvms_viz")
    assert "uvms_cbf_control" not in declared_dependencies("uvms_viz")


@pytest.mark.parametrize("package", sorted(PROJECT - {"uvms_msgs"}))
def test_package_xml_declares_exactly_the_project_imports(package):
    used = set(project_imports(package))
    runtime = {p for p, files in project_imports(package).items() if any("/test/" not in f for f in files)}
    declared = declared_dependencies(package)
    assert runtime <= declared, f"{package}: imported but not declared: {sorted(runtime - declared)}"
    extra = declared - used - INDIRECT.get(package, set())
    assert not extra, f"{package}: declared but never imported: {sorted(extra)}"


@pytest.mark.parametrize("package", sorted(PROJECT - {"uvms_msgs"}))
def test_package_xml_declares_every_third_party_import(package):
    problems = undeclared_third_party(package)
    assert not problems, f"{package}/package.xml: " + "; ".join(problems)


@pytest.mark.parametrize("package", sorted(PROJECT - {"uvms_msgs"}))
def test_every_declared_third_party_key_is_used(package):
    found = third_party_imports(package)
    used = {THIRD_PARTY_KEYS.get(m) for m in found["runtime"]} | INDIRECT_KEYS.get(package, set())
    declared = declared_keys(package) - PROJECT
    assert declared <= used, f"{package}: declared but never imported: {sorted(declared - used)}"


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


def test_the_third_party_check_can_fail(tmp_path):
    """An undeclared import planted in a copy of a package is found; so are a key missing from the table,
    and a test-only import declared nowhere."""
    pkg = tmp_path / "uvms_sim"
    (pkg / "uvms_sim").mkdir(parents=True)
    (pkg / "test").mkdir()
    (pkg / "package.xml").write_text((SRC / "uvms_sim" / "package.xml").read_text())
    (pkg / "uvms_sim" / "ok.py").write_text("import os\nimport numpy\nfrom rclpy.node import Node\n")
    (pkg / "test" / "helper.py").write_text("X = 1\n")
    (pkg / "test" / "test_x.py").write_text("import helper\nimport pytest\n")
    assert undeclared_third_party("uvms_sim", tmp_path) == []
    (pkg / "uvms_sim" / "bad.py").write_text("import scipy.linalg\nfrom frobnicate import x\n")
    (pkg / "test" / "test_y.py").write_text("import matplotlib.pyplot\n")
    problems = undeclared_third_party("uvms_sim", tmp_path)
    assert any("scipy" in p and "<exec_depend>python3-scipy</exec_depend> missing" in p for p in problems)
    assert any("frobnicate" in p and "THIRD_PARTY_KEYS" in p for p in problems)
    assert any("matplotlib" in p and "test_depend" in p for p in problems)
    assert len(problems) == 3, problems


# ------------------------------------------------------------------------- packages without ROS
# The analysis of a run and the campaigns run anywhere Python and the workspace's pure packages do: no
# rclpy, neither imported by one of their modules nor by a project module they import (at any depth, in
# a function too).
RCLPY_FREE = ("uvms_analysis", "uvms_campaign")


def module_file(module, src=SRC):
    """The source file of a project module (package/package/a/b.py or .../__init__.py), or None."""
    parts = module.split(".")
    if parts[0] not in PROJECT:
        return None
    base = src / parts[0] / pathlib.Path(*parts)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def imported_modules(path, src=SRC):
    """Every module an import statement of a file names (relative imports resolved; `from P import m`
    also gives P.m, which may be a module)."""
    rel = path.relative_to(src)
    package = ".".join(rel.parts[1:-1])  # uvms_x/uvms_x/a.py -> uvms_x
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                module = f"{base}.{node.module}" if node.module else base
            else:
                module = node.module
            out.add(module)
            out.update(f"{module}.{alias.name}" for alias in node.names)
    return out


def rclpy_importers(package, src=SRC):
    """{file: the rclpy modules it imports} over the package's runtime modules and every project module
    they reach through imports (empty: the package never brings rclpy in)."""
    todo = [p for p in sorted((src / package / package).rglob("*.py"))]
    seen, found = set(), {}
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        for module in imported_modules(path, src):
            if module.split(".")[0] == "rclpy":
                found.setdefault(str(path.relative_to(src)), set()).add(module)
            target = module_file(module, src)
            if target is not None and target not in seen:
                todo.append(target)
    return found


@pytest.mark.parametrize("package", RCLPY_FREE)
def test_analysis_and_campaign_import_no_rclpy(package):
    assert rclpy_importers(package) == {}, rclpy_importers(package)


@pytest.mark.parametrize("package", RCLPY_FREE)
def test_analysis_and_campaign_modules_load_without_rclpy(package):
    """Every module of the package imported in a fresh interpreter leaves rclpy unloaded."""
    modules = sorted(
        ".".join(p.relative_to(SRC / package).with_suffix("").parts)
        for p in (SRC / package / package).rglob("*.py")
        if p.name != "__init__.py"
    )
    code = (
        f"import importlib, sys\nfor m in {modules!r}:\n    importlib.import_module(m)\n"
        "print('rclpy' in sys.modules)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_the_rclpy_check_can_fail(tmp_path):
    """A module that reaches rclpy through another project module, in a function, is found."""
    for pkg, files in (
        ("uvms_analysis", {"a.py": "def f():\n    from uvms_ros_common import b\n"}),
        ("uvms_ros_common", {"b.py": "from .c import X\n", "c.py": "import rclpy.node\n"}),
    ):
        (tmp_path / pkg / pkg).mkdir(parents=True)
        for name, text in files.items():
            (tmp_path / pkg / pkg / name).write_text(text)
    assert rclpy_importers("uvms_analysis", tmp_path) == {
        "uvms_ros_common/uvms_ros_common/c.py": {"rclpy.node"}
    }
