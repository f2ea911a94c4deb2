"""run_graph: start simulator, kinematic_cbf, dynamic_cbf and recorder as separate processes (as if
in separate terminals) on an exclusive ROS domain, show progress, stop them cleanly after the
scenario's duration, then (with --analyze) analyse the bag.

This replaces a launch file (no launch/launch_ros on PyPI). Each node's output goes to
<bag>/logs/<node>.log.
"""

import argparse
import datetime
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import tempfile
import time

# The recorder only has to keep up on average (deep queues), the controllers and the simulator have
# deadlines: on a machine with fewer cores than busy nodes the recorder yields to them.
NICENESS = {"recorder": 5}

# The simulator starts sim time only when these are up, so the bag holds the run from its first tick.
WAIT_FOR_NODES = "['recorder', 'kinematic_cbf', 'dynamic_cbf']"

NODES = (  # (package, executable); started in this order, stopped in reverse
    ("uvms_bringup", "recorder"),
    ("uvms_cbf_control", "kinematic_cbf"),
    ("uvms_cbf_control", "dynamic_cbf"),
    ("uvms_sim", "simulator"),
)


def executable(package, name):
    from ament_index_python.packages import get_package_prefix

    path = pathlib.Path(get_package_prefix(package)) / "lib" / package / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"{path} is not an executable; is the workspace built?")
    return str(path)


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="run_graph",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  run_graph --scenario paper --analyze\n"
        "  run_graph --scenario paper_hard --duration 30 --set velocity_cbf=false "
        "--set energy_cbf=false --set kinematic_cbf=false",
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
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="controller ablation switch (kinematic_cbf, velocity_cbf, energy_cbf) = "
        "true/false, passed to both controllers; repeatable",
    )
    p.add_argument(
        "--sim-param",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="extra simulator parameter, e.g. noise_ratio:=0.1; repeatable",
    )
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a free one)")
    p.add_argument("--analyze", action="store_true", help="run the bag analysis afterwards")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    args = p.parse_args(argv)
    for item in args.set:
        name, _, value = item.partition("=")
        if name not in ("kinematic_cbf", "velocity_cbf", "energy_cbf") or value.lower() not in (
            "true",
            "false",
        ):
            p.error(f"--set {item!r}: expected kinematic_cbf|velocity_cbf|energy_cbf=true|false")
    if args.real_time_factor == 0.0 and not args.lockstep:
        p.error(
            "--real-time-factor 0 needs --lockstep (unpaced without lockstep races ahead of the controllers)"
        )
    if args.duration is not None and args.duration <= 0:
        p.error("--duration must be > 0")
    return args


class Graph:
    """The four node processes, their logs, and a clean stop (SIGINT, then SIGTERM, then SIGKILL)."""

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


def progress_node(env_domain):
    """A small rclpy node (in this process, same domain) that keeps the newest SimStatus."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from uvms_msgs.msg import SimStatus
    from uvms_ros_common import topics

    os.environ["ROS_DOMAIN_ID"] = str(env_domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rclpy.init(args=[])
    node = rclpy.create_node("run_graph_progress")
    latest = {}
    node.create_subscription(
        SimStatus,
        topics.SIM_STATUS,
        lambda m: latest.__setitem__("s", m),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE),
    )
    return rclpy, node, latest


def run(args):
    from uvms_bringup.domain import exclusive_domain, isolated_env
    from uvms_scenario.assembly import assemble
    from uvms_scenario.scenario import load_scenario
    from uvms_scenario.schema import ScenarioError

    try:  # every check a node would make at start-up, before any process is started
        scenario = load_scenario(args.scenario)
        assemble(scenario)
    except ScenarioError as exc:
        print(f"run_graph: scenario {args.scenario!r} rejected: {exc}", file=sys.stderr)
        return 2
    duration = scenario.duration if args.duration is None else args.duration
    repo = os.environ.get("UVMS_REPO_ROOT", os.getcwd())
    out_dir = pathlib.Path(args.output_dir or pathlib.Path(repo) / "bags").resolve()
    bag_name = args.bag_name or (datetime.datetime.now().strftime("%Y%m%d-%H%M%S") + f"_{scenario.name}")
    bag = out_dir / bag_name
    if bag.exists():
        print(f"run_graph: {bag} already exists", file=sys.stderr)
        return 2
    log_dir = pathlib.Path(tempfile.mkdtemp(prefix="uvms_run_logs_"))
    switches = [f"{n}:={v.lower()}" for n, _, v in (s.partition("=") for s in args.set)]
    with exclusive_domain(args.domain_id) as domain:
        env = isolated_env(domain)
        graph = Graph(env, log_dir)
        common = ["-p", f"scenario:={scenario.path}", "-p", "use_sim_time:=true"]
        rtf = args.real_time_factor if args.real_time_factor is not None else (0.0 if args.lockstep else 1.0)
        if args.lockstep:
            common += ["-p", "compute_on_inputs:=true"]
        print(
            f"[run_graph] scenario {scenario.name!r}, {duration:g} s sim time, ROS_DOMAIN_ID "
            f"{domain} (localhost only), bag {bag}",
            flush=True,
        )
        rclpy, node, latest = progress_node(domain)
        code = 0
        wall0 = time.monotonic()
        try:
            graph.start(
                "uvms_bringup",
                "recorder",
                [
                    "-p",
                    f"output_dir:={out_dir}",
                    "-p",
                    f"bag_name:={bag_name}",
                    "-p",
                    f"scenario_name:={scenario.name}",
                    "-p",
                    f"scenario_file:={scenario.path}",
                ],
            )
            for pkg, name in NODES[1:3]:
                graph.start(pkg, name, common + sum((["-p", s] for s in switches), []))
            graph.start(
                "uvms_sim",
                "simulator",
                [
                    "-p",
                    f"scenario:={scenario.path}",
                    "-p",
                    f"duration:={duration}",
                    "-p",
                    f"wait_for_nodes:={WAIT_FOR_NODES}",
                    "-p",
                    f"real_time_factor:={float(rtf)}",
                    "-p",
                    f"lockstep:={'true' if args.lockstep else 'false'}",
                ]
                + sum((["-p", s] for s in args.sim_param), []),
            )
            last_print = 0.0
            wall_started = time.monotonic()
            while True:
                rclpy.spin_once(node, timeout_sec=0.2)
                dead = graph.dead()
                status = latest.get("s")
                t_sim = (
                    0.0 if status is None else status.header.stamp.sec + 1e-9 * status.header.stamp.nanosec
                )
                if "simulator" in dead or (status is not None and status.finished):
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
        from uvms_bringup import analyze

        code = analyze.main([str(bag)])
    return code


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    return run(args)


if __name__ == "__main__":
    raise SystemExit(main())
