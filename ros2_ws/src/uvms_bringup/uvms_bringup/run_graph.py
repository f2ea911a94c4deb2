"""run_graph: start simulator, kinematic_cbf, dynamic_cbf, recorder and (unless --no-scene) the scene
publisher (uvms_viz: robot description, /tf, markers) as separate processes (as if in separate
terminals) on an exclusive ROS domain, show progress, stop them cleanly after the
scenario's duration, then (with --analyze) analyse the bag.

This replaces a launch file (no launch/launch_ros on PyPI). Each node's output goes to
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

from uvms_cbf_control.switches import NODE_SWITCH_NAMES, SWITCH_NAMES, SWITCH_TABLE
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

# The recorder and the scene publisher only have to keep up on average (deep queues), the controllers
# and the simulator have deadlines: on a machine with fewer cores than busy nodes the first two yield.
NICENESS = {"recorder": 5, "scene_publisher": 5}

DEFAULT_NAMESPACE = "uvms"  # uvms_ros_common.topics.DEFAULT_NAMESPACE, without its slash

# The simulator starts sim time only when these are up, so the bag holds the run from its first tick.
WAIT_FOR_NODES = "['recorder', 'kinematic_cbf', 'dynamic_cbf']"
# ... and, with the scene publisher, that one too (its /tf then starts with the run as well)
WAIT_FOR_NODES_WITH_SCENE = "['recorder', 'kinematic_cbf', 'dynamic_cbf', 'scene_publisher']"

# wall s to let the simulator finish by itself after its last status (it waits up to 3 s for acks)
SIMULATOR_EXIT_TIMEOUT_S = 10.0

NODES = (  # (package, executable); started in this order, stopped in reverse
    ("uvms_bringup", "recorder"),
    ("uvms_cbf_control", "kinematic_cbf"),
    ("uvms_cbf_control", "dynamic_cbf"),
    ("uvms_viz", "scene_publisher"),
    ("uvms_sim", "simulator"),
)
# --foxglove: started first (it serves whatever appears), stopped last; not waited for by the simulator
FOXGLOVE_NODE = ("uvms_bringup", "foxglove_bridge")
FOXGLOVE_PORT = 8765


def graph_nodes(args):
    """(package, executable) of every node of this run, in start order (pure)."""
    return ((FOXGLOVE_NODE,) if args.foxglove is not None else ()) + NODES


def executable(package, name):
    from ament_index_python.packages import get_package_prefix

    path = pathlib.Path(get_package_prefix(package)) / "lib" / package / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"{path} is not an executable; is the workspace built?")
    return str(path)


# run_graph --switch NAME=true|false: the switches the controller nodes take as ROS parameters; the others
# are scenario keys (--set KEY=VALUE)
SWITCHES_ELSEWHERE = {
    s.name: f"run_graph: --set {s.scenario_key}=false" for s in SWITCH_TABLE if not s.node_parameter
}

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
        default=DEFAULT_NAMESPACE,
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
    switches = parse_switches(args.switches, NODE_SWITCH_NAMES, SWITCHES_ELSEWHERE)
    args.switch_params = [f"{name}:={'true' if on else 'false'}" for name, on in switches.items()]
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
    from rclpy.validate_namespace import validate_namespace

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


def graph_arguments(namespace, private_clock=False, parameter_services=True):
    """The --ros-args every node of a graph gets (pure): its namespace, the clock remap of a private clock,
    the parameter-services switch."""
    out = ["-r", f"__ns:={namespace}"]
    if private_clock:
        out += ["-r", f"/clock:={namespace.rstrip('/')}/clock"]
    if not parameter_services:
        out += ["-p", "parameter_services:=false"]
    return out


def node_arguments(args, scenario_file, scenario_name, duration, out_dir, bag_name):
    """{node: its --ros-args list} for the nodes of the run (pure: what run() starts; the scene
    publisher unless --no-scene, the Foxglove bridge with --foxglove)."""
    graph = graph_arguments(args.namespace, args.private_clock, not args.no_parameter_services)
    nodes = graph_node_arguments(args, scenario_file, scenario_name, duration, out_dir, bag_name)
    return {name: graph + a for name, a in nodes.items()}


def graph_node_arguments(args, scenario_file, scenario_name, duration, out_dir, bag_name):
    """Each node's own --ros-args (without the graph's)."""
    from uvms_ros_common.topics import PROJECT_TOPICS

    common = ["-p", f"scenario:={scenario_file}", "-p", "use_sim_time:=true"]
    if args.lockstep:
        common += ["-p", "compute_on_inputs:=true"]
    rtf = args.real_time_factor if args.real_time_factor is not None else (0.0 if args.lockstep else 1.0)
    controllers = common + [a for p in (*args.switch_params, *args.ctrl_param) for a in ("-p", p)]
    nodes = {
        "recorder": [
            "-p",
            f"output_dir:={out_dir}",
            "-p",
            f"bag_name:={bag_name}",
            "-p",
            f"scenario_name:={scenario_name}",
            "-p",
            f"scenario_file:={scenario_file}",
        ]
        + ([] if args.scene else ["-p", f"topics:={list(PROJECT_TOPICS)}"]),  # no scene: not recorded
        "kinematic_cbf": list(controllers),
        "dynamic_cbf": list(controllers),
        **({"scene_publisher": ["-p", f"scenario:={scenario_file}"]} if args.scene else {}),
        "simulator": [
            "-p",
            f"scenario:={scenario_file}",
            "-p",
            f"duration:={duration}",
            "-p",
            f"wait_for_nodes:={WAIT_FOR_NODES_WITH_SCENE if args.scene else WAIT_FOR_NODES}",
            "-p",
            f"real_time_factor:={float(rtf)}",
            "-p",
            f"lockstep:={'true' if args.lockstep else 'false'}",
        ]
        + [a for p in args.sim_param for a in ("-p", p)],
    }
    if args.foxglove is not None:
        nodes["foxglove_bridge"] = ["-p", f"port:={args.foxglove}", "-p", "use_sim_time:=true"]
    return nodes


class Graph:
    """The node processes, their logs, and a clean stop (SIGINT, then SIGTERM, then SIGKILL)."""

    def __init__(self, env, log_dir):
        self.env = env
        self.log_dir = log_dir
        self.procs = {}

    def start(self, package, name, ros_args):
        log = open(self.log_dir / f"{name}.log", "w")
        cmd = [executable(package, name), "--ros-args", "--log-level", "info"] + ros_args
        niceness = NICENESS.get(name, 0)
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


def progress_node(env_domain, namespace=DEFAULT_NAMESPACE):
    """A small rclpy node (in this process, same domain) that keeps the newest SimStatus of the graph."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    from uvms_msgs.msg import SimStatus
    from uvms_ros_common import topics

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
    return rclpy, node, latest


def run(args, argv_text=""):
    from uvms_bringup.domain import DomainBusyError, exclusive_domain, isolated_env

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
    ros_args = node_arguments(args, scenario_file, scenario.name, duration, out_dir, bag_name)
    with stack:
        env = isolated_env(domain)
        graph = Graph(env, log_dir)
        print(
            f"[run_graph] scenario {scenario.name!r}, {duration:g} s sim time, ROS_DOMAIN_ID "
            f"{domain} (localhost only), namespace {args.namespace}"
            f"{' (private clock)' if args.private_clock else ''}, bag {bag}",
            flush=True,
        )
        rclpy, node, latest = progress_node(domain, args.namespace)
        code = 0
        wall0 = time.monotonic()
        try:
            if args.composed:  # one process: the simulator's end is the process's end
                from uvms_bringup.composed import container_arguments

                nodes = {name: a for name, a in ros_args.items() if name != "foxglove_bridge"}
                graph.start("uvms_bringup", "composed", container_arguments(nodes, log_dir))
                if "foxglove_bridge" in ros_args:
                    graph.start(*FOXGLOVE_NODE, ros_args["foxglove_bridge"])
            for pkg, name in () if args.composed else graph_nodes(args):
                if name in ros_args:
                    graph.start(pkg, name, ros_args[name])
            if args.foxglove is not None:
                print(f"[run_graph] Foxglove: open ws://localhost:{args.foxglove} in the app", flush=True)
            last_print = 0.0
            wall_started = time.monotonic()
            while True:
                rclpy.spin_once(node, timeout_sec=0.2)
                dead = graph.dead()
                status = latest.get("s")
                t_sim = (
                    0.0 if status is None else status.header.stamp.sec + 1e-9 * status.header.stamp.nanosec
                )
                if "simulator" in dead or "composed" in dead or (status is not None and status.finished):
                    break
                if dead:
                    print(f"[run_graph] node(s) exited early: {dead}; see {log_dir}", flush=True)
                    code = 1
                    break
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
        from uvms_analysis import analyze

        code = analyze.main([str(bag)] + (["--fail-unsafe"] if args.fail_unsafe else []))
    return code


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = parse_args(argv)
    except UsageError as exc:
        return usage_error("run_graph", exc)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    return run(args, shlex.join(argv))


if __name__ == "__main__":
    raise SystemExit(main())
