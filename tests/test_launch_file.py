"""The launch file for full Jazzy installs (ros2_ws/src/uvms_bringup/launch/uvms_graph.launch.py). launch
and launch_ros are not on PyPI, so it cannot run here: it is checked on its source (ast, never
imported) against what can be checked: it compiles, declares the documented arguments, starts the
executables setup.py installs (the same nodes as run_graph) with parameters those nodes declare, and
colcon installs it to share/uvms_bringup/launch."""

import ast
import re

from testenv import REPO_ROOT

from uvms_bringup import foxglove_bridge, recorder_node, run_graph
from uvms_cbf_control import controller_node_common
from uvms_sim import simulator_node

SRC = REPO_ROOT / "ros2_ws" / "src"
LAUNCH = SRC / "uvms_bringup" / "launch" / "uvms_graph.launch.py"
# parameters every rclpy node has
BUILTIN_PARAMETERS = {"use_sim_time"}


def tree():
    return ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


def entry_points(package):
    return set(re.findall(r'"(\w+) = \w+\.\w+:main"', (SRC / package / "setup.py").read_text()))


def launched_nodes():
    """(package, executable) of every Node(...) call, from its literal keyword arguments."""
    out = []
    for node in ast.walk(tree()):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "Node":
            kw = {k.arg: k.value for k in node.keywords}
            out.append((ast.literal_eval(kw["package"]), ast.literal_eval(kw["executable"])))
    return out


def test_it_compiles_and_defines_generate_launch_description():
    compile(LAUNCH.read_text(), str(LAUNCH), "exec")
    functions = {n.name for n in tree().body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions


def test_declared_arguments():
    assign = next(
        n for n in tree().body if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "ARGUMENTS"
    )
    arguments = {name: default for name, default, _ in ast.literal_eval(assign.value)}
    assert {"scenario", "record", "foxglove"} <= set(arguments)
    assert (
        arguments["scenario"] == "paper"
        and arguments["record"] == "true"
        and arguments["foxglove"] == "false"
    )
    assert int(arguments["foxglove_port"]) == foxglove_bridge.DEFAULT_PORT
    source = LAUNCH.read_text()
    for name in arguments:  # every declared argument is read
        assert f'"{name}"' in source.split("def flag")[1], name


def test_it_starts_run_graphs_nodes_and_not_a_second_tf_publisher():
    nodes = launched_nodes()
    for package, exe in nodes:
        if package.startswith("uvms_"):
            assert exe in entry_points(package), f"{package} has no executable {exe}"
    project = {n for n in nodes if n[0].startswith("uvms_")}
    assert project == set(run_graph.NODES) | {run_graph.FOXGLOVE_NODE}
    assert ("robot_state_publisher", "robot_state_publisher") not in nodes  # scene_publisher does its job
    for node in ast.walk(tree()):  # the project's nodes in the graph's namespace, as run_graph's
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "Node":
            kw = {k.arg: k.value for k in node.keywords}
            if ast.literal_eval(kw["package"]).startswith("uvms_"):
                assert getattr(kw.get("namespace"), "id", None) == "namespace", ast.dump(node)


def test_parameters_are_the_nodes_declared_ones():
    declared = {
        p.name
        for params in (
            simulator_node.PARAMETERS,
            controller_node_common.PARAMETERS,
            recorder_node.PARAMETERS,
            foxglove_bridge.PARAMETERS,
        )
        for p in params
    } | BUILTIN_PARAMETERS
    keys = {
        k.value
        for n in ast.walk(tree())
        if isinstance(n, ast.Dict)
        for k in n.keys
        if isinstance(k, ast.Constant) and isinstance(k.value, str)
    }
    assert keys and keys <= declared, sorted(keys - declared)


def test_colcon_installs_it():
    assert "launch/*.launch.py" in (SRC / "uvms_bringup" / "setup.py").read_text()
    installed = SRC.parent / "install" / "uvms_bringup" / "share" / "uvms_bringup" / "launch" / LAUNCH.name
    assert installed.is_file() and installed.read_text() == LAUNCH.read_text()
