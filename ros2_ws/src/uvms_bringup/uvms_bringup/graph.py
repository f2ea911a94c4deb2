"""The UVMS node graph, described once (pure, no rclpy): which nodes it has (package, executable = node
name, the class its executable runs), in which order they start, and which parameters and remaps each
gets for a run (GraphRun).

Every way to start the graph is built from this description and lists no node or parameter of its own:
run_graph starts graph_nodes(run) as processes (ros_arguments), run_graph --composed builds them in one
process (composed, from parameter_values), and launch/uvms_graph.launch.py turns them into launch_ros Nodes
(parameter_values, remaps).

Order: the Foxglove bridge first (it serves whatever appears), then the recorder, the controllers, the
scene publisher and the simulator last; run_graph stops them in reverse. The simulator starts sim time only
once the nodes before it (but the bridge) are up, so the bag holds the run from its first tick.
"""

from __future__ import annotations

from dataclasses import dataclass

import yaml

from uvms_ros_common import topics


@dataclass(frozen=True)
class NodeKind:
    name: str  # node name = executable name
    package: str
    module: str  # the executable's module (its PARAMETERS, its help)
    node_class: str | None  # the node's class in module, which composed builds (None: not composed)
    niceness: int = 0  # run_graph's nice value: >0 for nodes that only keep up on average (deep queues)


# The recorder and the scene publisher only have to keep up on average (deep queues), the controllers and
# the simulator have deadlines: on a machine with fewer cores than busy nodes the first two yield.
RECORDER = NodeKind("recorder", "uvms_bringup", "uvms_bringup.recorder_node", "Recorder", niceness=5)
KINEMATIC_CBF = NodeKind(
    "kinematic_cbf", "uvms_cbf_control", "uvms_cbf_control.kinematic_cbf_node", "KinematicCBFNode"
)
DYNAMIC_CBF = NodeKind(
    "dynamic_cbf", "uvms_cbf_control", "uvms_cbf_control.dynamic_cbf_node", "DynamicCBFNode"
)
SCENE_PUBLISHER = NodeKind(
    "scene_publisher", "uvms_viz", "uvms_viz.scene_publisher_node", "ScenePublisher", niceness=5
)
SIMULATOR = NodeKind("simulator", "uvms_sim", "uvms_sim.simulator_node", "Simulator")
# started beside a composed graph, as its own process: it serves the graph, it is not part of the run
FOXGLOVE_BRIDGE = NodeKind("foxglove_bridge", "uvms_bringup", "uvms_bringup.foxglove_bridge", None)
NODE_KINDS = (
    FOXGLOVE_BRIDGE,
    RECORDER,
    KINEMATIC_CBF,
    DYNAMIC_CBF,
    SCENE_PUBLISHER,
    SIMULATOR,
)  # start order
FOXGLOVE_PORT = 8765  # the bridge's WebSocket port unless asked otherwise (= foxglove_bridge.DEFAULT_PORT)


@dataclass(frozen=True)
class GraphRun:
    """What one run of the graph asks for."""

    scenario_file: str  # the scenario every node loads
    scenario_name: str
    duration: float  # sim s
    namespace: str = topics.DEFAULT_NAMESPACE  # of every node (absolute)
    record: bool = True
    output_dir: str | None = None  # parent of the bag (None: the recorder's default)
    bag_name: str | None = None  # (None: the recorder's default <time>_<scenario>)
    scene: bool = True  # the scene publisher (recorded too)
    lockstep: bool = False
    real_time_factor: float | None = None  # None: 0 (as fast as the graph allows) with lockstep, else 1
    switches: tuple[tuple[str, bool], ...] = ()  # ablation switches of both controllers (node parameters)
    controller_parameters: tuple[str, ...] = ()  # NAME:=VALUE (YAML value) of both controllers
    simulator_parameters: tuple[str, ...] = ()  # NAME:=VALUE of the simulator
    foxglove_port: int | None = None  # the Foxglove bridge on this port (None: no bridge)
    private_clock: bool = False  # sim time on NS/clock (every node remapped), not the global /clock
    parameter_services: bool = True


@dataclass(frozen=True)
class GraphNode:
    """One node of a run: its kind and what it gets."""

    kind: NodeKind
    parameters: tuple[tuple[str, object], ...]  # (name, value) in the order given
    extra_parameters: tuple[str, ...]  # NAME:=VALUE as the command line gave them
    remaps: tuple[tuple[str, str], ...]  # (from, to), besides the namespace


def graph_nodes(run: GraphRun) -> tuple[GraphNode, ...]:
    """The nodes of a run in start order, with their parameters and remaps (pure)."""
    kinds = [
        k
        for k in NODE_KINDS
        if (k is not FOXGLOVE_BRIDGE or run.foxglove_port is not None)
        and (k is not RECORDER or run.record)
        and (k is not SCENE_PUBLISHER or run.scene)
    ]
    remaps = (("/clock", f"{run.namespace.rstrip('/')}/clock"),) if run.private_clock else ()
    common = () if run.parameter_services else (("parameter_services", False),)
    waited = [k.name for k in kinds if k not in (FOXGLOVE_BRIDGE, SIMULATOR)]
    rtf = run.real_time_factor if run.real_time_factor is not None else (0.0 if run.lockstep else 1.0)
    controllers = (
        ("scenario", run.scenario_file),
        ("use_sim_time", True),
        *((("compute_on_inputs", True),) if run.lockstep else ()),
        *run.switches,
    )
    own = {
        FOXGLOVE_BRIDGE: ((("port", run.foxglove_port), ("use_sim_time", True)), ()),
        RECORDER: (
            (
                *((("output_dir", run.output_dir),) if run.output_dir is not None else ()),
                *((("bag_name", run.bag_name),) if run.bag_name is not None else ()),
                ("scenario_name", run.scenario_name),
                ("scenario_file", run.scenario_file),
                # without the scene publisher the scene topics are not recorded either
                *(() if run.scene else (("topics", list(topics.PROJECT_TOPICS)),)),
            ),
            (),
        ),
        KINEMATIC_CBF: (controllers, run.controller_parameters),
        DYNAMIC_CBF: (controllers, run.controller_parameters),
        SCENE_PUBLISHER: ((("scenario", run.scenario_file),), ()),
        SIMULATOR: (
            (
                ("scenario", run.scenario_file),
                ("duration", float(run.duration)),
                ("wait_for_nodes", waited),
                ("real_time_factor", float(rtf)),
                ("lockstep", run.lockstep),
            ),
            run.simulator_parameters,
        ),
    }
    return tuple(GraphNode(k, (*common, *own[k][0]), tuple(own[k][1]), remaps) for k in kinds)


def parameter_text(value) -> str:
    """A parameter value as a ROS argument writes it (NAME:=VALUE; rcl reads VALUE as YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def ros_arguments(node: GraphNode, namespace: str) -> list[str]:
    """The --ros-args of a node's process: the namespace and remaps (-r), then its parameters (-p)."""
    out = ["-r", f"__ns:={namespace}"]
    for src, dst in node.remaps:
        out += ["-r", f"{src}:={dst}"]
    for name, value in node.parameters:
        out += ["-p", f"{name}:={parameter_text(value)}"]
    for item in node.extra_parameters:
        out += ["-p", item]
    return out


def parameter_values(node: GraphNode) -> dict:
    """{name: value} a node receives, as rcl reads its -p NAME:=VALUE arguments (VALUE as YAML, "" kept):
    what composed puts in its parameters file and the launch file gives each Node."""
    items = [f"{name}:={parameter_text(value)}" for name, value in node.parameters] + list(
        node.extra_parameters
    )
    out = {}
    for item in items:
        name, _, text = item.partition(":=")
        out[name] = yaml.safe_load(text) if text != "" else ""
    return out
