"""What the kinematic_cbf and dynamic_cbf nodes share: their common parameters, the controller core
built from the scenario parameter, the plant-input subscriptions (QoS from uvms_ros_common.sensor_qos),
a sim-time control timer and the 1 Hz diagnostics (decided in uvms_cbf_control.controller_diagnostics).
Shell code only: the core takes every decision."""

import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from uvms_cbf_control.controller_diagnostics import CycleWindow, TickCounter, diagnose_controller
from uvms_cbf_control.core import DEFAULT_STALE_TIMEOUT_S, ControllerCore, Switches
from uvms_ros_common import topics
from uvms_ros_common.graph_node import GraphNode
from uvms_ros_common.node_runtime import (
    NODE_OPTIONS,
    PARAMETER_SERVICES,
    Throttle,
    assemble_scenario_parameter,
    publish_diagnostics,
    serve_parameters,
)
from uvms_ros_common.parameter_schema import Param, declare_all
from uvms_ros_common.plant_inputs import PlantInputs
from uvms_ros_common.sensor_qos import CHOICES as SENSOR_QOS_CHOICES
from uvms_ros_common.sensor_qos import LOCKSTEP_DEPTH, SensorQoS, sensor_profile

# Outputs keep a deep history so that a recorder that falls behind for a moment loses nothing.
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# Inputs keep only the newest sample: a controller that was descheduled for a moment must compute from
# the latest state, not work through a backlog of old samples one callback at a time (seen on the
# 2-core machine: the state used grew 10 ms older every two ticks until it went stale). zeta_r (the
# controllers' own topic) stays reliable; the sensor inputs take their reliability from sensor_qos.
LATEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
# ... except in lockstep (compute_on_inputs), which computes once per input stamp and so needs every valid
# sample: a topic has one history whatever the publisher, and with depth 1 a malformed sample arriving
# after the period's valid one displaced it before the callback took it; that period's inputs never
# completed and the simulator waited out lockstep_timeout (test_graph_faults' injector, whose first burst
# follows the state of t = 1 s: a 5 s stall at t = 1.000 s). The lockstep simulator publishes one state per
# period and waits for its tau, so there is no backlog to skip; 10 samples bound one if it runs without.
EVERY_SAMPLE = QoSProfile(depth=LOCKSTEP_DEPTH, reliability=ReliabilityPolicy.RELIABLE)

SCENARIO_PARAM = Param(
    "scenario", "paper", "scenario name (uvms_scenario share/scenarios) or path to a YAML file"
)
COMMON_PARAMETERS = (
    Param(
        "kinematic_cbf",
        True,
        "kinematic CBF filter on (ablation switch)",
        default_from="scenario kinematic.cbf_enabled",
    ),
    Param(
        "velocity_cbf",
        True,
        "velocity CBF row on (ablation switch)",
        default_from="scenario dynamic.velocity_cbf.enabled",
    ),
    Param(
        "energy_cbf",
        True,
        "energy CBF row on (ablation switch)",
        default_from="scenario dynamic.energy_cbf.enabled",
    ),
    Param(
        "compute_on_inputs",
        False,
        "compute once per new input stamp (odom, joint_states and wrench stamped alike; the torque "
        "layer also "
        "waits for the zeta_r of that stamp) instead of on the control timer: the lockstep graph",
    ),
    Param(
        "stale_timeout",
        DEFAULT_STALE_TIMEOUT_S,
        "an input sample older than this (s of sim time) is stale: the core holds its output",
        low=1e-3,
        high=10.0,
    ),
    Param(
        "sensor_qos",
        SensorQoS.AUTO.value,
        f"reliability of the {topics.JOINT_STATES}, {topics.ODOM}, {topics.WRENCH} subscriptions: "
        f"{' | '.join(SENSOR_QOS_CHOICES)}; best_effort matches reliable and best-effort publishers; auto = "
        "reliable with compute_on_inputs (lockstep needs every message), else best_effort",
        choices=SENSOR_QOS_CHOICES,
    ),
    PARAMETER_SERVICES,
)
PARAMETERS = (SCENARIO_PARAM,) + COMMON_PARAMETERS
USE_SIM_TIME_NOTE = (
    "use_sim_time (bool, false) is the standard ROS parameter: set it true in the graph "
    "so that the control timer runs on /clock.\n\n"
    f"Topic names are relative to the node's namespace ({topics.DEFAULT_NAMESPACE} by default; -r __ns:=/NS "
    "moves it).\nDiagnostics (uvms_cbf_control.controller_diagnostics) on /diagnostics once per wall second: "
    "ERROR on "
    "a QP failure,\na stale, non-finite or stopped input, WARN on slack, rejected or late inputs and missed "
    "control\nticks (the cycle after them says how many in its status message)."
)


class ControllerNode(GraphNode):
    """Base: builds the same ControllerCore the headless loop builds, and keeps validated inputs."""

    def __init__(self, name, rate_key):
        super().__init__(name, **NODE_OPTIONS)
        scenario_arg = declare_all(self, (SCENARIO_PARAM,))["scenario"]
        scenario, assembly = assemble_scenario_parameter(scenario_arg)
        values = declare_all(
            self,
            COMMON_PARAMETERS,
            defaults={
                "kinematic_cbf": bool(scenario.kinematic.cbf_enabled),
                "velocity_cbf": bool(scenario.dynamic.velocity_cbf.enabled),
                "energy_cbf": bool(scenario.dynamic.energy_cbf.enabled),
            },
        )
        serve_parameters(self, values["parameter_services"])
        sensor_qos = SensorQoS(values["sensor_qos"])  # one of the Param's choices (declare_all)
        self.stale_timeout = values["stale_timeout"]
        self.compute_on_inputs = values["compute_on_inputs"]
        self.last_computed_ns = -1
        self.scenario = scenario
        self.core = ControllerCore(
            assembly,
            Switches(
                kinematic_cbf=values["kinematic_cbf"],
                velocity_cbf=values["velocity_cbf"],
                energy_cbf=values["energy_cbf"],
            ),
            stale_timeout_s=self.stale_timeout,
            # free-running: the robust torque layer measures when its commands act (derivation note D32)
            asynchronous=not self.compute_on_inputs,
        )
        self.switches = self.core.switches
        self.inputs = PlantInputs()
        self.throttle = Throttle(2.0)
        sensors = sensor_profile(sensor_qos, self.compute_on_inputs)
        self.input_qos = EVERY_SAMPLE if self.compute_on_inputs else LATEST  # zeta_r (always reliable)
        self.input_subscriptions = [
            self.create_subscription(Odometry, topics.ODOM, self._guard(self.inputs.on_odometry), sensors),
            self.create_subscription(
                JointState, topics.JOINT_STATES, self._guard(self.inputs.on_joint_state), sensors
            ),
            self.create_subscription(WrenchStamped, topics.WRENCH, self._on_wrench, sensors),
        ]
        self.rate_hz = float(getattr(scenario.rates, rate_key))
        self.cycle = 0  # computed (published) cycles so far
        self.period = 0.0  # s since the previous cycle (0 for the first)
        self.ticks = TickCounter(round(1e9 / self.rate_hz))
        self.missed = 0  # control ticks that never ran between the previous cycle and this one
        if not self.compute_on_inputs:
            self.create_timer(1.0 / self.rate_hz, self._on_timer)
        self.cycle_window = CycleWindow(self.stale_timeout)
        publish_diagnostics(self, self._diagnose)

    def _diagnose(self, window_s):
        return diagnose_controller(self.cycle_window.close(window_s, self.rejected_total(), self.ticks.total))

    def _guard(self, handler):
        def callback(msg):
            self._after_input(handler(msg))

        return callback

    def _on_wrench(self, msg, info):
        """The wrench with its message info: the publication time for the end-to-end latency."""
        self._after_input(self.inputs.on_wrench(msg, info.get("source_timestamp") or 0))

    def _after_input(self, problem):
        if problem and self.throttle.ready(problem.split(":")[0]):
            self.get_logger().warn(f"rejected input {problem} (counts {self.inputs.rejected})")
        elif not problem and self.compute_on_inputs:
            self.maybe_compute()

    def rejected_total(self):
        """Plant-input messages rejected since start (all topics; the torque node adds zeta_r's)."""
        return int(sum(self.inputs.rejected.values()))

    def wait_message(self, missing):
        if self.throttle.ready("waiting"):
            self.get_logger().info(f"waiting for {', '.join(missing)}")

    def _on_timer(self):
        self.run_cycle(self.get_clock().now().nanoseconds)

    def run_cycle(self, now_ns):
        # the timer ran late (the node was descheduled, or /clock came in a burst): rcl skipped the ticks
        # in between; flagged in the cycle's status message and on /diagnostics (TICKS_MISSED)
        self.period, self.missed = self.ticks.before_cycle(now_ns)
        cycles = self.cycle
        self.control_step(now_ns, time.perf_counter())
        if self.cycle > cycles:  # computed and published, not still waiting for inputs
            self.ticks.count_cycle(now_ns, self.missed)

    def ready_stamp_ns(self):
        """compute_on_inputs: the stamp (int ns) of a complete set of inputs, or None. Here the three plant
        inputs stamped alike; the torque layer also needs zeta_r of that stamp."""
        return self.inputs.common_stamp_ns()

    def maybe_compute(self):
        """compute_on_inputs: one cycle per new complete input stamp, at that stamp's time."""
        ns = self.ready_stamp_ns()
        if ns is not None and ns > self.last_computed_ns:
            self.last_computed_ns = ns
            self.run_cycle(ns)

    def missed_note(self):
        """Appended to a cycle's status message when control ticks were missed before it."""
        return f"; {self.missed} tick(s) missed (period {self.period:.3f} s)" if self.missed else ""

    @staticmethod
    def stamp_msg(ns):
        """int ns -> builtin_interfaces/Time (the cycle's time: its tick, or its inputs' stamp)."""
        return Time(sec=int(ns) // 1_000_000_000, nanosec=int(ns) % 1_000_000_000)

    def control_step(self, now_ns, wall0):
        """One tick at sim time now_ns (int ns): snapshot the inputs, call the core, publish."""
        raise NotImplementedError
