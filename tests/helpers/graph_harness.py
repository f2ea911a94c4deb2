"""Start the node graph's processes for an integration test and read its bag back with rosbags.

Uses run_graph's nodes (the graph's description, uvms_bringup.graph) and its Graph class (separate
processes, logs per node) on the test's exclusive ROS domain. Reading is done here with rosbags directly
(not with the project's analysis code), so the integration tests check the recording independently of
uvms_analysis.
"""

import pathlib
import subprocess
import sys
import time

import numpy as np
from rosbags.rosbag2 import Reader
from testenv import REPO_ROOT, SCENARIO_DIR

from uvms_analysis.bagio import make_typestore
from uvms_bringup.graph import GraphRun, graph_nodes, ros_arguments
from uvms_bringup.run_graph import Graph

LOCKSTEP_TIMEOUT_S = 5.0


def start_graph(
    env,
    workdir,
    scenario="paper",
    duration=10.0,
    sim_params=(),
    controller_params=(),
    lockstep=True,
    namespace="/uvms",
    private_clock=False,
    scenario_file=None,
):
    """Start recorder, kinematic_cbf, dynamic_cbf and simulator; return (graph, bag_path).

    The nodes and their parameters are run_graph's (the graph's one description, uvms_bringup.graph) for a
    run without the scene publisher, paced at real time, recorded into workdir/bag; sim_params /
    controller_params: extra NAME:=VALUE parameters (as run_graph --sim-param / --ctrl-param).
    namespace / private_clock: as run_graph --namespace / --private-clock. scenario_file: a scenario YAML
    instead of the library's ``scenario``.

    lockstep (default): the simulator runs each control period only once its tau has arrived and the
    controllers compute on their inputs, paced at real time: what the graph computes does not depend on
    the machine's load (a period whose tau does not come within lockstep_timeout runs without it and is
    counted in SimStatus.lockstep_timeouts). lockstep=False: the free-running timers of a live system."""
    workdir = pathlib.Path(workdir)
    log_dir = workdir / "logs"
    log_dir.mkdir(parents=True, exist_ok=True)
    run = GraphRun(
        scenario_file=str(scenario_file or SCENARIO_DIR / f"{scenario}.yaml"),
        scenario_name=scenario,
        duration=duration,
        namespace=namespace,
        output_dir=str(workdir),
        bag_name="bag",
        scene=False,
        lockstep=lockstep,
        real_time_factor=1.0,
        controller_parameters=tuple(controller_params),
        # a machine stall shorter than this does not change what the graph computes (the timeout is the
        # safety net for a dead controller, exercised by the killed-node test)
        simulator_parameters=((f"lockstep_timeout:={LOCKSTEP_TIMEOUT_S}",) if lockstep else ())
        + tuple(sim_params),
        private_clock=private_clock,
    )
    graph = Graph(env, log_dir)
    for node in graph_nodes(run):
        graph.start(node.kind.package, node.kind.name, ros_arguments(node, namespace))
    return graph, workdir / "bag"


def wait_for_exit(graph, name, timeout):
    """Wait until process `name` exits; return its exit code (None on timeout)."""
    proc = graph.procs[name][0]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            return proc.returncode
        time.sleep(0.2)
    return None


def wait_for_sim_time(env, t_s, timeout, clock_topic="/clock"):
    """Wait until the graph's sim time (its ``clock_topic``) has reached ``t_s``; return the first clock
    value >= t_s that was seen (s), or None if none came within ``timeout`` wall s. A test that must act
    at a point of the run waits for it here, on the run's own clock, not for a wall-clock interval (under
    load the graph's sim time runs slower than the wall clock)."""
    helper = REPO_ROOT / "tests" / "helpers" / "sim_clock.py"
    proc = subprocess.Popen(
        [sys.executable, str(helper), repr(float(t_s)), clock_topic],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return None
    return float(out.split()[-1]) if proc.returncode == 0 and out.startswith("sim time") else None


def wait_for_log(workdir, name, text, timeout):
    """Wait until node ``name``'s log holds ``text``; True if it did within ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in log_text(workdir, name):
            return True
        time.sleep(0.1)
    return False


def read_bag(bag):
    """{topic: [(log_time_ns, message), ...]} for every topic in the bag."""
    store = make_typestore()
    out = {}
    with Reader(bag) as reader:
        for conn, log_time, raw in reader.messages():
            out.setdefault(conn.topic, []).append((log_time, store.deserialize_cdr(raw, conn.msgtype)))
    return out


def diagnostics_of(messages, node):
    """[(log_time_ns, DiagnosticStatus)] of the node named ``node`` (fully qualified, e.g.
    /uvms/dynamic_cbf) in a bag's /diagnostics messages."""
    return [(t, s) for t, m in messages for s in m.status if s.name == node]


def key_values(status):
    """{key: value} of a DiagnosticStatus."""
    return {kv.key: kv.value for kv in status.values}


def stamp(msg_header_stamp):
    return msg_header_stamp.sec + 1e-9 * msg_header_stamp.nanosec


def series(messages, getter):
    return np.array([getter(m) for _, m in messages], dtype=float)


def log_text(workdir, name):
    return (pathlib.Path(workdir) / "logs" / f"{name}.log").read_text()
