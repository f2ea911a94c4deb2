"""Shell-side helpers every node of the project uses (rclpy; no control math here).

- ``run_node``: ``main()`` body with ``--help``, clean exit on Ctrl-C and SIGTERM (no traceback),
  and an exit code of 2 with a one-line message when a parameter is invalid (a value, a --params-file
  that cannot be read or parsed or has no section for the node, ROS arguments rcl refuses).
- ``assemble_scenario_parameter``: the scenario a node was given, loaded and assembled, or a one-line
  ParameterValueError.
- ``Throttle``: at most one log line per key and period, with a count of what was suppressed.
- ``serve_parameters``: the standard rcl_interfaces parameter services (``ros2 param list/get/describe``),
  unless the node's ``parameter_services`` parameter is false.
- ``publish_diagnostics``: a node's diagnosis (diagnostic_levels.Diagnosis) on /diagnostics once per wall
  second.
"""

import gc
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.parameter_service import ParameterService
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from std_msgs.msg import String

from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario
from uvms_scenario.schema import ScenarioError

from . import diagnostic_messages, topics
from .lean_executor import LeanExecutor
from .parameter_schema import (
    Param,
    ParameterValueError,
    parameter_file_problem,
    parameter_files,
    read_parameter_file,
)

# Every node starts in the project's namespace (/uvms; moved with --ros-args -r __ns:=/NS, which rcl
# applies over this default) and creates its parameter services itself, after reading the
# ``parameter_services`` parameter (serve_parameters): on by default, as every ROS node; off saves the
# services' executor time (measured in docs/performance.md).
NODE_OPTIONS = dict(namespace=topics.DEFAULT_NAMESPACE, start_parameter_services=False)

PARAMETER_SERVICES = Param(
    "parameter_services",
    True,
    "serve the standard parameter services (ros2 param list/get/describe); false saves their executor "
    "time on a loaded machine (run_graph --no-parameter-services)",
)


def serve_parameters(node, enabled):
    """Create the node's rcl_interfaces parameter services (what rclpy's start_parameter_services does)."""
    if enabled:
        node.parameter_service = ParameterService(node)


# /diagnostics: reliable, a few samples (1 Hz), as diagnostic_updater publishes it.
DIAGNOSTICS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
DIAGNOSTICS_PERIOD_S = 1.0


def publish_diagnostics(node, diagnose, period_s=DIAGNOSTICS_PERIOD_S):
    """Every ``period_s`` of WALL time (steady clock: the report keeps coming when sim time stops, which
    is when it matters), publish ``diagnose(window_s)`` (a diagnostic_levels.Diagnosis of the last window) on
    /diagnostics as one DiagnosticStatus named by the node's fully qualified name, stamped with the node's
    clock (sim time under use_sim_time, so it lines up with the run)."""
    publisher = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, DIAGNOSTICS_QOS)
    mark = [time.monotonic()]
    name = node.get_fully_qualified_name()

    def tick():
        now = time.monotonic()
        window, mark[0] = now - mark[0], now
        status = diagnostic_messages.to_status(diagnose(window), name)
        publisher.publish(diagnostic_messages.to_array(node.get_clock().now().to_msg(), [status]))

    node.create_timer(period_s, tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
    return publisher


# Latched: a node that starts later (the simulator) still gets every earlier announcement.
READY_QOS = QoSProfile(
    depth=20, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def announce_ready_when_matched(node, subscriptions, period_s=0.1):
    """Publish the node's name on topics.READY once every subscription has matched a publisher
    (checked on the steady clock: sim time has not started yet). The simulator starts sim time only
    when its wait_for_nodes have announced, so no node misses the first period's messages."""
    publisher = node.create_publisher(String, topics.READY, READY_QOS)
    timer = None

    def check():
        if all(s.get_publisher_count() > 0 for s in subscriptions):
            publisher.publish(String(data=node.get_name()))
            timer.cancel()

    timer = node.create_timer(period_s, check, clock=Clock(clock_type=ClockType.STEADY_TIME))
    return publisher


def assemble_scenario_parameter(value):
    """(Scenario, Assembly) of a node's ``scenario`` parameter (a name or a YAML path)."""
    try:
        scenario = load_scenario(value)
        return scenario, assemble(scenario)
    except (ScenarioError, ValueError, OSError) as exc:
        raise ParameterValueError(f"scenario {value!r}: {exc}") from None


class Throttle:
    """Rate-limit repeated log messages: ``if throttle.ready('nan_wrench'): log(...)``."""

    def __init__(self, period_s=2.0):
        self.period_s = period_s
        self._last = {}
        self.suppressed = {}

    def ready(self, key):
        now = time.monotonic()
        if now - self._last.get(key, -1e9) >= self.period_s:
            self._last[key] = now
            return True
        self.suppressed[key] = self.suppressed.get(key, 0) + 1
        return False


def wants_help(argv):
    """True if -h/--help appears before any --ros-args section."""
    args = list(argv[1:])
    if "--ros-args" in args:
        args = args[: args.index("--ros-args")]
    return "-h" in args or "--help" in args


def _stop_future(node):
    if not hasattr(node, "_uvms_stop_future"):
        node._uvms_stop_future = Future()
    return node._uvms_stop_future


def request_stop(node):
    """Make run_node's spin return after the current callback (e.g. the simulation is over)."""
    future = _stop_future(node)
    if not future.done():
        future.set_result(True)


def run_node(node_factory, help_text, args=None):
    """Create the node, spin it until Ctrl-C / SIGTERM / ``node.finished``, then clean up.

    ``node_factory()`` builds the node (after rclpy.init). A node may call ``request_stop(node)``
    to end spinning, and define ``close()`` (called before destroy) and ``exit_code`` (returned).
    Returns the process exit code.
    """
    argv = sys.argv if args is None else args
    if wants_help(argv):
        print(help_text)
        return 0
    try:  # the --params-file files, before rcl reads them (rcl's parse errors are not one line)
        files = {path: read_parameter_file(path) for path in parameter_files(argv)}
    except ParameterValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    try:
        rclpy.init(args=argv)
    except RCLError as exc:  # a --ros-args rcl refuses (e.g. a parameters file it cannot parse)
        reason = " ".join(str(exc).split(", at /")[0].split())
        print(f"error: invalid ROS arguments ({reason})", file=sys.stderr)
        return 2
    node = None
    code = 0
    try:
        node = node_factory()
        declared = node.get_parameters_by_prefix("")
        for path, sections in files.items():
            problem = parameter_file_problem(path, sections, node.get_fully_qualified_name(), declared)
            if problem:
                raise ParameterValueError(problem)
        # A steady-clock heartbeat: the executor's wait returns at least every 0.5 s and sees a
        # context shut down by SIGTERM even if the signal's wake-up was missed (seen once in CI: a
        # node idle after its inputs stopped never left its wait), whatever the node's ROS clock.
        node.create_timer(0.5, lambda: None, clock=Clock(clock_type=ClockType.STEADY_TIME))
        # Everything built so far (imports, model, solver) lives for the whole run: move it out of
        # the garbage collector's reach, so that no full collection (14-22 ms measured after start-up,
        # more on a busy machine) lands in a control cycle.
        gc.collect()
        gc.freeze()
        executor = LeanExecutor()  # rclpy's SingleThreadedExecutor, less Python per wake-up (lean_executor)
        executor.add_node(node)
        executor.spin_until_future_complete(_stop_future(node))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():  # a real error, not the context shut down by SIGTERM mid-spin
            raise
    except ParameterValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            code = code or getattr(node, "exit_code", 0)
            node.destroy_node()
        rclpy.try_shutdown()
    return code
