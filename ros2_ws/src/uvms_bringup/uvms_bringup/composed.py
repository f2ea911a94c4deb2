"""composed: the graph's nodes (those of uvms_bringup.graph with a node class: recorder, kinematic_cbf,
dynamic_cbf, scene_publisher, simulator) in ONE process, spun by one single-threaded executor, as a
component container holds components.

    composed --ros-args --params-file FILE

FILE is a ROS 2 parameters file with one section per node (`simulator: {ros__parameters: {...}}`); the
nodes of its sections are built, each with the parameters of its section, from the same classes the
separate executables run (nothing of a node is changed or copied). `run_graph --composed` writes FILE
from the parameters the graph's description gives the nodes (container_arguments below; the same values
the separate processes get) and starts this executable instead of them. Messages between the nodes still
go through the middleware (rclpy has no intra-process transport), but one process instead of five: one
Python interpreter, one DDS participant, one executor wait set, no cross-process scheduling on a busy
machine.

The run ends as the simulator's does: once its duration is reached the executor keeps spinning until
every subscriber has acknowledged the simulator's last samples (the recorder is one of them, in this
process) or ACK_TIMEOUT_S, then the recorder closes its bag. Ctrl-C / SIGTERM stop it cleanly.

Exit codes: 0 the run ended; 1 the simulator failed (non-finite plant state); 2 bad usage or an invalid
parameter.
"""

from __future__ import annotations

import gc
import importlib
import pathlib
import sys
import time
from collections.abc import Sequence

import rclpy
import yaml
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException

from uvms_ros_common.lean_executor import LeanExecutor
from uvms_ros_common.parameter_schema import ParameterValueError

from .graph import NODE_KINDS, GraphNode, parameter_values

# node name -> (module, class) of the node, for the nodes of the graph that are composable
# (uvms_bringup.graph), in start order (the simulator last)
NODE_CLASSES = {k.name: (k.module, k.node_class) for k in NODE_KINDS if k.node_class is not None}
ACK_TIMEOUT_S = 3.0  # as the separate simulator waits for its subscribers' acknowledgements
PARAMS_FILE_NAME = "composed_params.yaml"


def params_document(nodes: Sequence[GraphNode]) -> dict:
    """The parameters file's content for the nodes of a run (pure); each section matches the node in any
    namespace ("/**/NAME"), the namespace being one remap of the whole process."""
    unknown = sorted({n.kind.name for n in nodes} - set(NODE_CLASSES))
    if unknown:
        raise ValueError(f"no composable node {unknown}; known: {list(NODE_CLASSES)}")
    return {f"/**/{n.kind.name}": {"ros__parameters": parameter_values(n)} for n in nodes}


def container_arguments(nodes: Sequence[GraphNode], namespace: str, directory) -> list:
    """Write the parameters file of the nodes of a run into DIRECTORY; return the ROS arguments that start
    this executable with it (what run_graph --composed passes): the graph's remaps (namespace, private
    clock), which every node of a graph has alike and which so apply to the whole process, and the file."""
    remaps = {n.remaps for n in nodes}
    if len(remaps) > 1:
        raise ValueError(f"the nodes' remaps differ ({sorted(remaps)}): one process has one set")
    path = pathlib.Path(directory) / PARAMS_FILE_NAME
    path.write_text(yaml.safe_dump(params_document(nodes), sort_keys=False))
    remap_args = [a for src, dst in (remaps.pop() if remaps else ()) for a in ("-r", f"{src}:={dst}")]
    return ["-r", f"__ns:={namespace}", *remap_args, "--params-file", str(path)]


def params_file_of(argv) -> str | None:
    """The --params-file of a command line, or None."""
    args = list(argv)
    for flag, value in zip(args, args[1:]):
        if flag == "--params-file":
            return value
    return None


HELP = (__doc__ or "").strip()


def build_nodes(names):
    """The node objects, in NODE_CLASSES order, for the given names (their modules imported here: a node
    module imports its own stack, the controller's or the simulator's, only for a process that runs it)."""
    nodes = {}
    for name, (module, cls) in NODE_CLASSES.items():
        if name in names:
            nodes[name] = getattr(importlib.import_module(module), cls)()
    return nodes


def spin_until_acknowledged(executor, simulator, timeout_s):
    """Spin on until every subscriber acknowledged the simulator's samples (or timeout_s wall)."""
    deadline = time.monotonic() + timeout_s
    zero = Duration(nanoseconds=0)
    while time.monotonic() < deadline:
        if all(pub.wait_for_all_acked(zero) for pub in simulator.publishers):
            return True
        executor.spin_once(timeout_sec=0.01)
    return False


def main(args=None) -> int:
    argv = sys.argv if args is None else args
    if "-h" in argv[1:] or "--help" in argv[1:]:
        print(HELP)
        return 0
    path = params_file_of(argv)
    if path is None:
        print("composed: error: needs --ros-args --params-file FILE (see composed --help)", file=sys.stderr)
        return 2
    try:
        sections = yaml.safe_load(pathlib.Path(path).read_text()) or {}
        names = {str(key).rsplit("/", 1)[-1] for key in sections}  # "/**/simulator" or "simulator"
    except (OSError, yaml.YAMLError) as exc:
        print(f"composed: error: {path}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    if "simulator" not in names or not names <= set(NODE_CLASSES):
        known = list(NODE_CLASSES)
        print(
            f"composed: error: {path}: sections {sorted(names)}; need simulator, of {known}", file=sys.stderr
        )
        return 2

    rclpy.init(args=argv)
    nodes, code = {}, 0
    try:
        nodes = build_nodes(names)
        sim = nodes["simulator"]
        sim.create_timer(0.5, lambda: None, clock=Clock(clock_type=ClockType.STEADY_TIME))  # heartbeat
        gc.collect()
        gc.freeze()  # as run_node: no full collection of the start-up objects in a control cycle
        executor = LeanExecutor()
        for node in nodes.values():
            executor.add_node(node)
        while rclpy.ok() and not sim.finished:
            executor.spin_once(timeout_sec=0.5)
        if rclpy.ok() and not spin_until_acknowledged(executor, sim, ACK_TIMEOUT_S):
            sim.get_logger().warn(
                f"not every subscriber acknowledged the last samples within {ACK_TIMEOUT_S} s"
            )
        code = getattr(sim, "exit_code", 0)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ParameterValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        for node in reversed(list(nodes.values())):
            if node is not nodes.get("simulator"):  # the simulator's close waits for acks: done above
                close = getattr(node, "close", None)
                if close is not None:
                    close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    raise SystemExit(main())
