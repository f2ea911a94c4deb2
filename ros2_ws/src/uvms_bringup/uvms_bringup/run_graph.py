"""run_graph: start simulator, kinematic_cbf, dynamic_cbf, recorder and (unless --no-scene) the scene
publisher (uvms_viz: robot description, /tf, markers) as separate processes (as if in separate
terminals) on an exclusive ROS domain, show progress, stop them cleanly after the
scenario's duration, then (with --analyze) analyse the bag.

The nodes, their order and their parameters are the graph's one description (uvms_bringup.graph), from
which launch/uvms_graph.launch.py (full installs) and `composed` are built too. Each node's output goes to
<bag>/logs/<node>.log.

Two kinds of settings, two syntaxes (the same in every tool of the project):
  KEY=VALUE     the project's own keys: --set takes a dotted scenario key (as headless and campaign
                --set), --switch an ablation switch (as headless --switch)
  NAME:=VALUE   ROS parameters, as after --ros-args -p: --sim-param (simulator), --ctrl-param (both
                controllers)

Names: every node runs in the namespace --namespace (default uvms: topics /uvms/...; /clock and
/diagnostics stay global). Two graphs may share a domain (--domain-id D --shared-domain) under two
namespaces; each then needs its own sim time: --private-clock remaps the graph's /clock to /NS/clock in
every node of the graph.
"""

import argparse
import contextlib
import datetime
import os
import pathlib
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import rclpy
from ament_index_python.packages import get_package_prefix
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.validate_namespace import validate_namespace

from uvms_analysis import analyze
from uvms_cbf_control.switches import NODE_SWITCH_NAMES, SWITCH_NAMES, SWITCH_TABLE
from uvms_msgs.msg import SimStatus
from uvms_ros_common import topics
from uvms_ros_common.cli import (
    ArgumentParser,
    UsageError,
    one_line,
    parse_overrides,
    parse_switches,
    usage_error,
)
from uvms_ros_common.scenario_cli import make_scenario, scenario_yaml
from uvms_scenario.assembly import assemble
from uvms_scenario.schema import ScenarioError

from .composed import container_arguments
from .domain import DomainBusyError, exclusive_domain, isolated_env
from .graph import FOXGLOVE_PORT, NODE_KINDS, GraphRun, graph_nodes, ros_arguments

# wall s to let the simulator finish by itself after its last status (it waits up to 3 s for acks)
SIMULATOR_EXIT_TIMEOUT_S = 10.0

# run_graph --switch NAME=true|false: the switches the controller nodes take as ROS parameters; the others
# are scenario keys (--set KEY=VALUE)
SWITCHES_ELSEWHERE = {
    s.name: f"run_graph: --set {s.scenario_key}=false" for s in SWITCH_TABLE if not s.node_parameter
}


def executable(package, name):
    path = pathlib.Path(get_package_prefix(package)) / "lib" / package / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"{path} is not an executable; is the workspace built?")
    return str(path)


EPILOG = """\
examples:
  run_graph --scenario paper --analyze
  run_graph --scenario paper_hard --duration 30 --switch velocity_cbf=false --switch energy_cbf=false \\
      --switch kinematic_cbf=false --analyze --fail-unsafe     # the ablation: UNSAFE, exit code 3
  run_graph --scenario paper --set contact.k=330 --set sensor.noise_rel=0.02
  run_graph --scenario paper --sim-param noise_ratio:=0.1 --ctrl-param stale_timeout:=0.2

With --set the scenario as run (overrides applied, defaults filled, validated) is what every node loads
and what the bag's scenario.yaml holds.

exit codes:
  0    the run completed (with --analyze: and was analysed; SAFE, or UNSAFE without --fail-unsafe)
  3    with --analyze --fail-unsafe: the run is UNSAFE
  1    a node failed or exited early, no bag was written, or the bag could not be analysed
  2    bad usage, an invalid scenario or --set, the bag directory exists, or the --domain-id is held
       by another run (one line on stderr, nothing started)
  130  interrupted (Ctrl-C); the graph is stopped and the bag closed
"""


def _ros_parameter(option, item):
    """'NAME:=VALUE' -> the same string; UsageError for anything else (e.g. NAME=VALUE)."""
    name, sep, _ = item.partition(":=")
    if not sep or not name or any(c in name for c in " =:"):
        raise UsageError(f"{option} {item!r}: expected NAME:=VALUE (a ROS parameter, as after -p)")
    return item


def build_parser():
    p = ArgumentParser(
        prog="run_graph",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG,
    )
    p.add_argument("--scenario", default="paper", help="scenario name or YAML path (default paper)")
    p.add_argument(
        "--duration", type=float, default=None, help="sim seconds to run (default: the scenario duration)"
    )
    p.add_argument("--output-dir", default=None, help="parent directory of the bag (default bags/)")
    p.add_argument("--bag-name", default="", help="bag directory name (default <time>_<scenario>)")
    p.add_argument(
        "--real-time-factor",
        type=float,
        default=None,
        help=(
            "simulator pacing, sim s per wall s (default 1; with --lockstep default 0 = as fast as the "
            "graph allows)"
        ),
    )
    p.add_argument(
        "--lockstep",
        action="store_true",
        help="deterministic run: the simulator advances each control period only once its tau has arrived "
        "and the controllers compute on their inputs (the recorded tau equals the headless run's)",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="scenario key override (dotted key, VALUE parsed as YAML), e.g. contact.k=330, as headless "
        "--set; repeatable; the result is re-validated and is the scenario every node loads",
    )
    p.add_argument(
        "--switch",
        dest="switches",
        action="append",
        default=[],
        metavar="NAME=true|false",
        help=f"ablation switch {', '.join(NODE_SWITCH_NAMES)} of both controllers (default: the "
        "scenario's), as headless --switch; repeatable",
    )
    p.add_argument(
        "--ctrl-param",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="extra ROS parameter of both controllers, e.g. stale_timeout:=0.2; repeatable",
    )
    p.add_argument(
        "--sim-param",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="extra ROS parameter of the simulator, e.g. noise_ratio:=0.1; repeatable",
    )
    p.add_argument(
        "--domain-id",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID, 0..232 (default: a free one); one another run holds is refused",
    )
    p.add_argument(
        "--no-scene",
        dest="scene",
        action="store_false",
        help="do not start the scene publisher (robot description, /tf, /tf_static, scene markers; "
        "default: started, and recorded in the bag)",
    )
    p.add_argument(
        "--foxglove",
        nargs="?",
        type=int,
        const=FOXGLOVE_PORT,
        default=None,
        metavar="PORT",
        help=f"also start foxglove_bridge: the graph live in the Foxglove app at ws://localhost:PORT "
        f"(default {FOXGLOVE_PORT}; layout docs/foxglove/uvms.json)",
    )
    p.add_argument(
        "--namespace",
        default=topics.DEFAULT_NAMESPACE,
        metavar="NS",
        help="namespace of every node of the graph, recorder included (default uvms: topics /uvms/...)",
    )
    p.add_argument(
        "--private-clock",
        action="store_true",
        help="the graph's sim time on /NS/clock instead of the global /clock (every node remapped), so that "
        "several graphs can share a domain; off by default (ROS tools expect /clock)",
    )
    p.add_argument(
        "--shared-domain",
        action="store_true",
        help="hold --domain-id shared, not exclusively: other --shared-domain runs may use it at the same "
        "time (give each its own --namespace and --private-clock)",
    )
    p.add_argument(
        "--no-parameter-services",
        action="store_true",
        help="start the nodes without their parameter services (ros2 param); saves CPU on a loaded machine",
    )
    p.add_argument(
        "--composed",
        action="store_true",
        help="run recorder, controllers, scene publisher and simulator in ONE process with one executor "
        "(uvms_bringup composed, as a component container) instead of one process each",
    )
    p.add_argument("--analyze", action="store_true", help="run the bag analysis afterwards")
    p.add_argument(
        "--fail-unsafe", action="store_true", help="with --analyze: exit with code 3 when the run is UNSAFE"
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def parse_args(argv):
    """Parsed and checked arguments; UsageError (one line) for a bad command line."""
    args = build_parser().parse_args(argv)
    for item in args.overrides:
        if ":=" in item:
            raise UsageError(
                f"--set {item!r}: expected KEY=VALUE, a dotted scenario key (NAME:=VALUE is for ROS "
                "parameters: --ctrl-param, --sim-param)"
            )
        name = item.partition("=")[0].strip()
        if name in SWITCH_NAMES:
            raise UsageError(
                f"--set {item!r}: {name} is an ablation switch, not a scenario key: use --switch {item}"
            )
    args.switch_values = tuple(parse_switches(args.switches, NODE_SWITCH_NAMES, SWITCHES_ELSEWHERE).items())
    args.ctrl_param = [_ros_parameter("--ctrl-param", item) for item in args.ctrl_param]
    args.sim_param = [_ros_parameter("--sim-param", item) for item in args.sim_param]
    if args.real_time_factor == 0.0 and not args.lockstep:
        raise UsageError(
            "--real-time-factor 0 needs --lockstep (unpaced without lockstep races ahead of the controllers)"
        )
    if args.duration is not None and args.duration <= 0:
        raise UsageError("--duration must be > 0")
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        raise UsageError(f"--domain-id {args.domain_id}: a ROS_DOMAIN_ID is 0..232")
    if args.foxglove is not None and not 0 <= args.foxglove <= 65535:
        raise UsageError(f"--foxglove {args.foxglove}: a port is 0..65535")
    if args.fail_unsafe and not args.analyze:
        raise UsageError("--fail-unsafe needs --analyze")
    args.namespace = "/" + "/".join(part for part in args.namespace.split("/") if part)
    try:
        validate_namespace(args.namespace)
    except Exception as exc:  # rclpy's InvalidNamespaceException
        raise UsageError(f"--namespace {args.namespace!r}: {' '.join(str(exc).split())}") from None
    if args.shared_domain and args.domain_id is None:
        raise UsageError("--shared-domain needs --domain-id (the domain the graphs share)")
    if args.private_clock and args.namespace == "/":
        raise UsageError("--private-clock needs a --namespace (the clock moves to /NS/clock)")
    return args


def scenario_as_run(args):
    """The scenario of --scenario with the --set overrides applied (re-validated and assembled).
    UsageError (one line) if it is invalid."""
    scenario = make_scenario(args.scenario, parse_overrides(args.overrides))
    try:
        assemble(scenario)  # every check a node would make at start-up, before any process is started
    except ScenarioError as exc:
        raise UsageError(f"scenario {args.scenario!r} rejected: {one_line(exc)}") from None
    return scenario


def write_scenario(scenario, directory, argv_text):
    """Write the scenario as run to DIRECTORY/<name>.yaml (what the nodes load); return the path."""
    path = pathlib.Path(directory) / f"{scenario.name}.yaml"
    path.write_text(scenario_yaml(scenario, f"run_graph {argv_text}"))
    return str(path)


def graph_run(args, scenario_file, scenario_name, duration, out_dir, bag_name) -> GraphRun:
    """What a run_graph command line asks of the graph (pure; uvms_bringup.graph builds the nodes)."""
    return GraphRun(
        scenario_file=str(scenario_file),
        scenario_name=scenario_name,
        duration=duration,
        namespace=args.namespace,
        output_dir=str(out_dir),
        bag_name=bag_name,
        scene=args.scene,
        lockstep=args.lockstep,
        real_time_factor=args.real_time_factor,
        switches=args.switch_values,
        controller_parameters=tuple(args.ctrl_param),
        simulator_parameters=tuple(args.sim_param),
        foxglove_port=args.foxglove,
        private_clock=args.private_clock,
        parameter_services=not args.no_parameter_services,
    )


def node_arguments(args, scenario_file, scenario_name, duration, out_dir, bag_name):
    """{node: its --ros-args list} for the nodes of the run, in start order (pure: what run() starts; the
    scene publisher unless --no-scene, the Foxglove bridge with --foxglove)."""
    run = graph_run(args, scenario_file, scenario_name, duration, out_dir, bag_name)
    return {n.kind.name: ros_arguments(n, run.namespace) for n in graph_nodes(run)}


class Graph:
    """The node processes, their logs, and a clean stop (SIGINT, then SIGTERM, then SIGKILL)."""

    def __init__(self, env, log_dir):
        self.env = env
        self.log_dir = log_dir
        self.procs = {}

    def start(self, package, name, ros_args):
        log = open(self.log_dir / f"{name}.log", "w")
        cmd = [executable(package, name), "--ros-args", "--log-level", "info"] + ros_args
        niceness = next((k.niceness for k in NODE_KINDS if k.name == name), 0)  # the graph's description
        self.procs[name] = (
            subprocess.Popen(
                cmd,
                env=self.env,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=(lambda: os.nice(niceness)) if niceness else None,
            ),
            log,
        )

    def cpu_seconds(self):
        """User + system CPU seconds of each running node process (Linux /proc)."""
        ticks = os.sysconf("SC_CLK_TCK")
        out = {}
        for name, (proc, _) in self.procs.items():
            try:
                fields = pathlib.Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
                out[name] = (int(fields[11]) + int(fields[12])) / ticks
            except (OSError, IndexError, ValueError):
                out[name] = float("nan")
        return out

    def dead(self):
        return {n: p.returncode for n, (p, _) in self.procs.items() if p.poll() is not None}

    def stop(self, name, timeout=15.0):
        proc, log = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.terminate()
                try:
                    proc.wait(5.0)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        log.close()
        return proc.returncode

    def stop_all(self):
        return {name: self.stop(name) for name in reversed(list(self.procs))}


def progress_node(env_domain, namespace=topics.DEFAULT_NAMESPACE):
    """A small rclpy node (in this process, same domain) that keeps the newest SimStatus of the graph."""
    os.environ["ROS_DOMAIN_ID"] = str(env_domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    # no rclpy signal handler: Ctrl-C is run_graph's own (KeyboardInterrupt: stop the graph, exit 130);
    # with rclpy's, a SIGINT during spin_once shut the context down and ended in a traceback
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("run_graph_progress")
    latest = {}
    node.create_subscription(
        SimStatus,
        topics.absolute(topics.SIM_STATUS, namespace),
        lambda m: latest.__setitem__("s", m),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
    )
    return node, latest


def start_nodes(graph, nodes, composed, namespace, log_dir):
    """Start the run's nodes (uvms_bringup.graph), one process each in start order, or (composed) those with
    a node class in one composed process and the others beside it."""
    if composed:  # one process: the simulator's end is the process's end
        inside = [n for n in nodes if n.kind.node_class is not None]
        graph.start("uvms_bringup", "composed", container_arguments(inside, namespace, log_dir))
        nodes = [n for n in nodes if n.kind.node_class is None]
    for n in nodes:
        graph.start(n.kind.package, n.kind.name, ros_arguments(n, namespace))


def watch(graph, node, latest, args, duration, log_dir, wall0) -> int:
    """Spin the progress node until the simulator ends (0) or another node exits early (1); progress lines
    every 5 s wall unless --quiet."""
    last_print = 0.0
    while True:
        rclpy.spin_once(node, timeout_sec=0.2)
        dead = graph.dead()
        status = latest.get("s")
        t_sim = 0.0 if status is None else status.header.stamp.sec + 1e-9 * status.header.stamp.nanosec
        if "simulator" in dead or "composed" in dead or (status is not None and status.finished):
            return 0
        if dead:
            print(f"[run_graph] node(s) exited early: {dead}; see {log_dir}", flush=True)
            return 1
        now = time.monotonic()
        if not args.quiet and now - last_print >= 5.0:
            last_print = now
            if status is None:
                print(f"[run_graph] waiting for the simulator ({now - wall0:.0f} s)", flush=True)
            else:
                print(
                    f"[run_graph] t = {t_sim:6.1f} / {duration:g} s  RTF "
                    f"{status.real_time_factor:4.2f}  tau age {status.tau_age:.3f} s"
                    f"{'  SAFE COMMAND' if status.safe_command_active else ''}",
                    flush=True,
                )


def run(args, argv_text=""):
    try:
        scenario = scenario_as_run(args)
    except UsageError as exc:
        return usage_error("run_graph", exc)
    duration = scenario.duration if args.duration is None else args.duration
    repo = os.environ.get("UVMS_REPO_ROOT", os.getcwd())
    out_dir = pathlib.Path(args.output_dir or pathlib.Path(repo) / "bags").resolve()
    bag_name = args.bag_name or (datetime.datetime.now().strftime("%Y%m%d-%H%M%S") + f"_{scenario.name}")
    bag = out_dir / bag_name
    if bag.exists():
        print(f"run_graph: error: {bag} already exists", file=sys.stderr)
        return 2
    stack = contextlib.ExitStack()
    try:
        domain = stack.enter_context(exclusive_domain(args.domain_id, shared=args.shared_domain))
    except DomainBusyError as exc:
        print(f"run_graph: error: {exc}", file=sys.stderr)
        return 2
    log_dir = pathlib.Path(tempfile.mkdtemp(prefix="uvms_run_logs_"))
    scenario_file = scenario.path
    if args.overrides:
        scenario_dir = pathlib.Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="uvms_run_")))
        scenario_file = write_scenario(scenario, scenario_dir, argv_text)
    nodes = graph_nodes(graph_run(args, scenario_file, scenario.name, duration, out_dir, bag_name))
    with stack:
        env = isolated_env(domain)
        graph = Graph(env, log_dir)
        print(
            f"[run_graph] scenario {scenario.name!r}, {duration:g} s sim time, ROS_DOMAIN_ID "
            f"{domain} (localhost only), namespace {args.namespace}"
            f"{' (private clock)' if args.private_clock else ''}, bag {bag}",
            flush=True,
        )
        node, latest = progress_node(domain, args.namespace)
        code = 0
        wall0 = time.monotonic()
        try:
            start_nodes(graph, nodes, args.composed, args.namespace, log_dir)
            if args.foxglove is not None:
                print(f"[run_graph] Foxglove: open ws://localhost:{args.foxglove} in the app", flush=True)
            wall_started = time.monotonic()
            code = watch(graph, node, latest, args, duration, log_dir, wall0)
            time.sleep(0.5)  # let the last messages reach the recorder
            cpu = graph.cpu_seconds()
            wall = time.monotonic() - wall_started
            cpu_share = {n: round(100.0 * c / wall, 1) for n, c in cpu.items()}
            print(f"[run_graph] CPU use over {wall:.1f} s wall (% of one core): {cpu_share}", flush=True)
            # the simulator leaves by itself at the end of a run, once its subscribers have acknowledged
            # the last samples (Simulator.close): a SIGINT now would cut the recorder's end of the run
            with contextlib.suppress(subprocess.TimeoutExpired):
                graph.procs["composed" if args.composed else "simulator"][0].wait(SIMULATOR_EXIT_TIMEOUT_S)
        except KeyboardInterrupt:
            print("[run_graph] interrupted; stopping the graph", flush=True)
            code = 130
        finally:
            codes = graph.stop_all()
            node.destroy_node()
            rclpy.try_shutdown()
        print(
            f"[run_graph] stopped after {time.monotonic() - wall0:.1f} s wall; exit codes {codes}", flush=True
        )
        bad = {n: c for n, c in codes.items() if c not in (0, None)}
        if bad and code == 0:
            code = 1
            print(f"[run_graph] non-zero exit codes: {bad}", file=sys.stderr)
    if bag.is_dir():
        shutil.move(str(log_dir), str(bag / "logs"))
        print(f"[run_graph] bag and logs: {bag}", flush=True)
    else:
        print(f"[run_graph] no bag was written; logs in {log_dir}", file=sys.stderr)
        return code or 1
    if args.analyze and code in (0,):
        code = analyze.main([str(bag)] + (["--fail-unsafe"] if args.fail_unsafe else []))
    return code


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    # SIGINT stops the graph (KeyboardInterrupt) however run_graph was started: a process started in the
    # background of a non-interactive shell inherits SIGINT ignored, and Python then installs no handler
    # (seen: the suite run as `bash -c '... &'` - run_graph ran on through the Foxglove test's SIGINT)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        args = parse_args(argv)
    except UsageError as exc:
        return usage_error("run_graph", exc)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    return run(args, shlex.join(argv))


if __name__ == "__main__":
    raise SystemExit(main())
