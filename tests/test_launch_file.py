"""The launch file for full Jazzy installs (ros2_ws/src/uvms_bringup/launch/uvms_graph.launch.py). launch
and launch_ros are not on PyPI, so the file is run here against stand-ins of the part of their API it uses
(each stand-in takes exactly the keyword arguments the real class documents and records them): for every
evaluation of its arguments it must start run_graph's nodes (package, executable, namespace, remaps) with
run_graph's parameters (the graph's one description, uvms_bringup.graph), end with the simulator, and
declare the documented arguments; its project executables exist and every parameter it passes is one the
node declares; colcon installs it."""

import ast
import importlib.util
import re
import sys
import types

import pytest
import yaml
from testenv import REPO_ROOT

from uvms_bringup import foxglove_bridge, graph, run_graph
from uvms_scenario.scenario import load_scenario

SRC = REPO_ROOT / "ros2_ws" / "src"
LAUNCH = SRC / "uvms_bringup" / "launch" / "uvms_graph.launch.py"
# parameters every rclpy node has
BUILTIN_PARAMETERS = {"use_sim_time"}
# the launch API the file may use: module -> names (the stand-ins below)
LAUNCH_API = {
    "launch": {"LaunchDescription"},
    "launch.actions": {"DeclareLaunchArgument", "EmitEvent", "OpaqueFunction", "RegisterEventHandler"},
    "launch.event_handlers": {"OnProcessExit"},
    "launch.events": {"Shutdown"},
    "launch.substitutions": {"LaunchConfiguration"},
    "launch_ros.actions": {"Node"},
}


class Recorded:
    def __init__(self, **kwargs):
        self.kwargs = kwargs


# Stand-ins with the real signatures' keyword names (launch 3.4 / launch_ros 0.26, Jazzy); a keyword the
# real class does not take is a TypeError here as there.
class LaunchDescription(Recorded):
    def __init__(self, initial_entities=None):
        super().__init__(initial_entities=initial_entities)


class DeclareLaunchArgument(Recorded):
    def __init__(self, name, *, default_value=None, description=None, choices=None):
        super().__init__(name=name, default_value=default_value, description=description)


class OpaqueFunction(Recorded):
    def __init__(self, *, function, args=None, kwargs=None):
        super().__init__(function=function)


class RegisterEventHandler(Recorded):
    def __init__(self, event_handler):
        super().__init__(event_handler=event_handler)


class OnProcessExit(Recorded):
    def __init__(self, *, target_action=None, on_exit=None):
        super().__init__(target_action=target_action, on_exit=on_exit)


class EmitEvent(Recorded):
    def __init__(self, *, event):
        super().__init__(event=event)


class Shutdown(Recorded):
    def __init__(self, *, reason="reason not given"):
        super().__init__(reason=reason)


class LaunchConfiguration:
    def __init__(self, variable_name, *, default=None):
        self.name = variable_name

    def perform(self, context):
        return context[self.name]


class Node(Recorded):
    def __init__(
        self,
        *,
        executable,
        package=None,
        name=None,
        namespace=None,
        exec_name=None,
        parameters=None,
        remappings=None,
        ros_arguments=None,
        arguments=None,
        output="log",
    ):
        super().__init__(
            executable=executable,
            package=package,
            name=name,
            namespace=namespace,
            parameters=parameters,
            remappings=remappings,
            ros_arguments=ros_arguments,
            arguments=arguments,
            output=output,
        )


@pytest.fixture
def launch_module(monkeypatch):
    """The launch file, imported with the stand-ins in place of launch and launch_ros."""
    for module, names in LAUNCH_API.items():
        parts = module.split(".")
        for i in range(1, len(parts) + 1):
            name = ".".join(parts[:i])
            if name not in sys.modules or not isinstance(sys.modules[name], types.ModuleType):
                monkeypatch.setitem(sys.modules, name, types.ModuleType(name))
            elif getattr(sys.modules[name], "__file__", None):  # a real launch: do not shadow it silently
                pytest.fail(f"{name} is installed: run the launch file for real instead")
        for n in names:
            setattr(sys.modules[module], n, globals()[n])
    spec = importlib.util.spec_from_file_location("uvms_graph_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def evaluate(launch_module, **arguments):
    """(declared arguments {name: default}, the entities the OpaqueFunction returns for those values)."""
    desc = launch_module.generate_launch_description()
    entities = desc.kwargs["initial_entities"]
    declared = {
        e.kwargs["name"]: e.kwargs["default_value"] for e in entities if isinstance(e, DeclareLaunchArgument)
    }
    (opaque,) = [e for e in entities if isinstance(e, OpaqueFunction)]
    context = {**declared, **arguments}
    return declared, opaque.kwargs["function"](context)


def run_graph_nodes(argv, scenario, duration):
    """{executable: (package, namespace, parameters as the node receives them, remaps)} that run_graph
    starts for a command line (its --ros-args read as rcl reads them)."""
    args = run_graph.parse_args(argv)
    out = {}
    packages = {k.name: k.package for k in graph.NODE_KINDS}
    ros = run_graph.node_arguments(args, scenario.path, scenario.name, duration, "/out", "bag")
    for name, items in ros.items():
        params, remaps, namespace = {}, [], None
        for flag, item in zip(items[::2], items[1::2], strict=True):
            key, _, value = item.partition(":=")
            if flag == "-r" and key == "__ns":
                namespace = value
            elif flag == "-r":
                remaps.append((key, value))
            else:
                params[key] = yaml.safe_load(value) if value != "" else ""
        out[name] = (packages[name], namespace, params, remaps)
    return out


def launched(entities):
    nodes = [e for e in entities if isinstance(e, Node)]
    return {
        n.kwargs["executable"]: (
            n.kwargs["package"],
            n.kwargs["namespace"],
            *n.kwargs["parameters"],
            n.kwargs["remappings"],
        )
        for n in nodes
    }, nodes


def test_it_compiles_and_uses_only_the_standins_api():
    tree = ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    used = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module.split(".")[0] in ("launch", "launch_ros"):
            used.setdefault(node.module, set()).update(a.name for a in node.names)
    assert used and all(names <= LAUNCH_API.get(module, set()) for module, names in used.items()), used


def test_declared_arguments(launch_module):
    declared, _ = evaluate(launch_module)
    assert declared == {
        "scenario": "paper",
        "duration": "0",
        "record": "true",
        "lockstep": "false",
        "foxglove": "false",
        "foxglove_port": str(foxglove_bridge.DEFAULT_PORT),
    }
    with pytest.raises(ValueError, match="expected true or false"):
        evaluate(launch_module, record="yes")


@pytest.mark.parametrize(
    "arguments,argv",
    [
        ({}, []),
        ({"lockstep": "true", "duration": "5"}, ["--lockstep", "--duration", "5"]),
        ({"foxglove": "true", "foxglove_port": "9001"}, ["--foxglove", "9001"]),
        ({"scenario": "paper_hard"}, ["--scenario", "paper_hard"]),
    ],
)
def test_it_starts_run_graphs_nodes_with_run_graphs_parameters(launch_module, arguments, argv):
    """The same nodes, in the same order, namespace, remaps and parameters as run_graph for the same
    settings; only the recorder's bag location differs (run_graph always names it, the launch file leaves
    the recorder's default)."""
    _, entities = evaluate(launch_module, **arguments)
    got, nodes = launched(entities)
    scenario = load_scenario(arguments.get("scenario", "paper"))
    duration = float(arguments.get("duration", "0")) or scenario.duration
    want = run_graph_nodes(argv, scenario, duration)
    assert list(got) == list(want)  # the same nodes in the same (start) order
    for name in want:
        package, namespace, params, remaps = want[name]
        if name == "recorder":
            params = {k: v for k, v in params.items() if k not in ("output_dir", "bag_name")}
        assert got[name] == (package, namespace, params, remaps), name
    assert ("robot_state_publisher" not in got) and ("scene_publisher" in got)  # scene_publisher does its job
    (handler,) = [e for e in entities if isinstance(e, RegisterEventHandler)]
    exit_handler = handler.kwargs["event_handler"]
    assert exit_handler.kwargs["target_action"] is nodes[-1] and nodes[-1].kwargs["executable"] == "simulator"
    (shutdown,) = exit_handler.kwargs["on_exit"]
    assert isinstance(shutdown.kwargs["event"], Shutdown)


def test_without_recording_the_simulator_waits_for_the_others(launch_module):
    _, entities = evaluate(launch_module, record="false")
    got, _ = launched(entities)
    assert "recorder" not in got
    assert got["simulator"][2]["wait_for_nodes"] == ["kinematic_cbf", "dynamic_cbf", "scene_publisher"]


def entry_points(package):
    return set(re.findall(r'"(\w+) = \w+\.\w+:main"', (SRC / package / "setup.py").read_text()))


def test_every_node_is_an_installed_executable_and_gets_only_declared_parameters(launch_module):
    _, entities = evaluate(launch_module, foxglove="true", lockstep="true")
    _, nodes = launched(entities)
    kinds = {k.name: k for k in graph.NODE_KINDS}
    assert {n.kwargs["executable"] for n in nodes} == set(kinds)
    for n in nodes:
        kind = kinds[n.kwargs["executable"]]
        assert kind.name in entry_points(kind.package), f"{kind.package} has no executable {kind.name}"
        declared = {p.name for p in importlib.import_module(kind.module).PARAMETERS} | BUILTIN_PARAMETERS
        (params,) = n.kwargs["parameters"]
        assert set(params) <= declared, (kind.name, sorted(set(params) - declared))


def test_colcon_installs_it():
    assert "launch/*.launch.py" in (SRC / "uvms_bringup" / "setup.py").read_text()
    installed = SRC.parent / "install" / "uvms_bringup" / "share" / "uvms_bringup" / "launch" / LAUNCH.name
    assert installed.is_file() and installed.read_text() == LAUNCH.read_text()
