"""The UVMS node graph on a full ROS 2 Jazzy install: what run_graph starts (recorder, kinematic_cbf,
dynamic_cbf, scene_publisher, simulator; optionally foxglove_bridge), with the same parameters as
run_graph. scene_publisher (uvms_viz) does what robot_state_publisher would do with the same URDF
(/robot_description, /tf_static, /tf of the arm joints) plus world_ned -> base_link from the vehicle
state and the scene markers, so robot_state_publisher is not started: two publishers of the same
transforms would race. The launch ends when the
simulator ends (its scenario duration); Ctrl-C stops every node (SIGINT: the recorder closes its bag).

    ros2 launch uvms_bringup uvms_graph.launch.py scenario:=paper record:=true foxglove:=true

Arguments: scenario (name or YAML path), duration (s, 0 = the scenario's), record, lockstep, foxglove,
foxglove_port. run_graph (`ros2 run uvms_bringup run_graph`) does the same without launch, with an
exclusive ROS_DOMAIN_ID, progress lines and --analyze; tests/test_launch_file.py checks this file
against setup.py's executables and run_graph's parameters (launch is not on PyPI, so it is not run there).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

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
    ("foxglove_port", "8765", "foxglove_bridge WebSocket port"),
)


def flag(context, name):
    value = LaunchConfiguration(name).perform(context).strip().lower()
    if value not in ("true", "false"):
        raise ValueError(f"launch argument {name}:={value}: expected true or false")
    return value == "true"


def nodes(context):
    """The graph's nodes for the evaluated launch arguments (run_graph.node_arguments, as parameters)."""
    from uvms_ros_common import topics
    from uvms_scenario.scenario import load_scenario

    scenario = load_scenario(LaunchConfiguration("scenario").perform(context))
    duration = float(LaunchConfiguration("duration").perform(context)) or scenario.duration
    record, lockstep, foxglove = flag(context, "record"), flag(context, "lockstep"), flag(context, "foxglove")
    controllers = {"scenario": str(scenario.path), "use_sim_time": True, "compute_on_inputs": lockstep}
    wait_for = (["recorder"] if record else []) + ["kinematic_cbf", "dynamic_cbf", "scene_publisher"]
    # the project's nodes go in the table's namespace when its names are relative (run_graph does the same)
    relative = [t for t in topics.PROJECT_TOPICS if not t.startswith("/")]
    namespace = topics.DEFAULT_NAMESPACE if relative else ""
    out = []
    if foxglove:
        port = int(LaunchConfiguration("foxglove_port").perform(context))
        out.append(
            Node(
                package="uvms_bringup",
                executable="foxglove_bridge",
                namespace=namespace,
                output="screen",
                parameters=[{"port": port, "use_sim_time": True}],
            )
        )
    if record:
        out.append(
            Node(
                package="uvms_bringup",
                executable="recorder",
                namespace=namespace,
                output="screen",
                parameters=[{"scenario_name": scenario.name, "scenario_file": str(scenario.path)}],
            )
        )
    out += [
        Node(
            package="uvms_cbf_control",
            executable="kinematic_cbf",
            namespace=namespace,
            output="screen",
            parameters=[controllers],
        ),
        Node(
            package="uvms_cbf_control",
            executable="dynamic_cbf",
            namespace=namespace,
            output="screen",
            parameters=[controllers],
        ),
        Node(
            package="uvms_viz",
            executable="scene_publisher",
            namespace=namespace,
            output="screen",
            parameters=[{"scenario": str(scenario.path), "use_sim_time": True}],
        ),
    ]
    simulator = Node(
        package="uvms_sim",
        executable="simulator",
        namespace=namespace,
        output="screen",
        parameters=[
            {
                "scenario": str(scenario.path),
                "duration": float(duration),
                "wait_for_nodes": wait_for,
                "real_time_factor": 0.0 if lockstep else 1.0,
                "lockstep": lockstep,
            }
        ],
    )
    end_with_simulator = RegisterEventHandler(
        OnProcessExit(
            target_action=simulator,
            on_exit=[EmitEvent(event=Shutdown(reason="the simulator finished the scenario"))],
        )
    )
    return [*out, simulator, end_with_simulator]


def generate_launch_description():
    return LaunchDescription(
        [
            DeclareLaunchArgument(name, default_value=default, description=text)
            for name, default, text in ARGUMENTS
        ]
        + [OpaqueFunction(function=nodes)]
    )
