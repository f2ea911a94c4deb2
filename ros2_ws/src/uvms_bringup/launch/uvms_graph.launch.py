"""The UVMS node graph on a full ROS 2 Jazzy install, built from the graph's one description
(uvms_bringup.graph, as run_graph and composed are): the same nodes in the same order with the same
parameters (recorder, kinematic_cbf, dynamic_cbf, scene_publisher, simulator; optionally foxglove_bridge).
scene_publisher (uvms_viz) does what robot_state_publisher would do with the same URDF (/robot_description,
/tf_static, /tf of the arm joints) plus world_ned -> base_link from the vehicle state and the scene
markers, so robot_state_publisher is not started: two publishers of the same transforms would race. The
launch ends when the simulator ends (its scenario duration); Ctrl-C stops every node (SIGINT: the recorder
closes its bag).

    ros2 launch uvms_bringup uvms_graph.launch.py scenario:=paper record:=true foxglove:=true

Arguments: scenario (name or YAML path), duration (s, 0 = the scenario's), record, lockstep, foxglove,
foxglove_port. run_graph (`ros2 run uvms_bringup run_graph`) does the same without launch, with an
exclusive ROS_DOMAIN_ID, progress lines and --analyze; tests/test_launch_file.py runs this file against
stand-ins of the launch API (launch is not on PyPI) and compares its nodes with run_graph's.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from uvms_bringup.graph import FOXGLOVE_PORT, SIMULATOR, GraphRun, graph_nodes, parameter_values
from uvms_scenario.scenario import load_scenario

ARGUMENTS = (  # (name, default, description)
    ("scenario", "paper", "scenario name (share/uvms_scenario/scenarios) or YAML path"),
    ("duration", "0", "sim seconds to run; 0 = the scenario's duration"),
    ("record", "true", "record the run to bags/<time>_<scenario>/ (rosbag2 MCAP) with the recorder"),
    (
        "lockstep",
        "false",
        "deterministic run: the simulator waits for each period's tau (as run_graph --lockstep)",
    ),
    ("foxglove", "false", "serve the topics to the Foxglove app (foxglove_bridge, ws://localhost:PORT)"),
    ("foxglove_port", str(FOXGLOVE_PORT), "foxglove_bridge WebSocket port"),
)


def flag(context, name):
    value = LaunchConfiguration(name).perform(context).strip().lower()
    if value not in ("true", "false"):
        raise ValueError(f"launch argument {name}:={value}: expected true or false")
    return value == "true"


def graph_run(context) -> GraphRun:
    """The graph run the evaluated launch arguments ask for."""
    scenario = load_scenario(LaunchConfiguration("scenario").perform(context))
    foxglove = flag(context, "foxglove")
    return GraphRun(
        scenario_file=str(scenario.path),
        scenario_name=scenario.name,
        duration=float(LaunchConfiguration("duration").perform(context)) or scenario.duration,
        record=flag(context, "record"),
        lockstep=flag(context, "lockstep"),
        foxglove_port=int(LaunchConfiguration("foxglove_port").perform(context)) if foxglove else None,
    )


def nodes(context):
    """The graph's nodes (uvms_bringup.graph) as launch_ros Nodes, and the end of the launch with the
    simulator's."""
    run = graph_run(context)
    out = []
    for node in graph_nodes(run):
        out.append(
            Node(
                package=node.kind.package,
                executable=node.kind.name,
                namespace=run.namespace,
                output="screen",
                parameters=[parameter_values(node)],
                remappings=list(node.remaps),
            )
        )
        if node.kind is SIMULATOR:
            simulator = out[-1]
    end_with_simulator = RegisterEventHandler(
        OnProcessExit(
            target_action=simulator,
            on_exit=[EmitEvent(event=Shutdown(reason="the simulator finished the scenario"))],
        )
    )
    return [*out, end_with_simulator]


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(name, default_value=default, description=text)
            for name, default, text in ARGUMENTS
        ]
        + [OpaqueFunction(function=nodes)]
    )
