"""simulator: integrate the true UVMS plant (uvms_model) at a fixed physics step, paced to wall time,
and publish sim time, joint states, vehicle odometry, a noisy F/T wrench and the contact ground truth.

Thin shell: the plant, the contact, the current, the initial state and the sensor noise are the same
objects the headless closed loop uses (uvms_scenario.assembly), so a node-graph run and a headless
run of one scenario integrate the same plant from the same initial state. The simulator knows no
controller: it depends on the model, the scenario and the messages only.
"""

import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from uvms_model.sensor import true_wrench_in_sensor
from uvms_msgs.msg import AppliedCommand, ContactState, GeneralizedForce, SimStatus
from uvms_ros_common import msg_conversions as mc
from uvms_ros_common import topics
from uvms_ros_common.graph_node import GraphNode
from uvms_ros_common.node_runtime import (
    NODE_OPTIONS,
    PARAMETER_SERVICES,
    READY_QOS,
    Throttle,
    assemble_scenario_parameter,
    publish_diagnostics,
    request_stop,
    run_node,
    serve_parameters,
)
from uvms_ros_common.parameter_schema import Param, ParameterValueError, declare_all, render_help
from uvms_ros_common.sensor_qos import LOCKSTEP_DEPTH
from uvms_scenario.assembly import build_plant, build_sensor
from uvms_sim import pacing
from uvms_sim.plant_guard import divergence, rate_limits
from uvms_sim.simulator_diagnostics import SimulatorWindow, diagnose_simulator

PARAMETERS = (
    Param("scenario", "paper", "scenario name (uvms_scenario share/scenarios) or path to a YAML file"),
    Param(
        "real_time_factor",
        1.0,
        "sim seconds per wall second; 0 = as fast as the graph allows (requires lockstep)",
        low=0.0,
        high=1000.0,
    ),
    Param("clock_rate_hz", 100.0, "/clock publish rate (sim time), Hz", low=1.0, high=1e4),
    Param("state_rate_hz", 100.0, f"{topics.ODOM}, {topics.JOINT_STATES} rate, Hz", low=1.0, high=1e4),
    Param("sensor_rate_hz", 100.0, f"{topics.WRENCH} (F/T sensor) rate, Hz", low=1.0, high=1e4),
    Param(
        "truth_rate_hz",
        200.0,
        f"{topics.CONTACT_TRUE} (ground truth, for analysis) rate, Hz",
        low=1.0,
        high=1e4,
    ),
    Param(
        "noise_ratio",
        -1.0,
        "F/T noise std as a fraction of f_d (torques: x lever); -1 = scenario value",
        low=-1.0,
        high=1.0,
    ),
    Param("noise_abs", -1.0, "F/T absolute noise std (N, N m); -1 = scenario value", low=-1.0, high=100.0),
    Param("sensor_bias", [0.0] * 6, "constant F/T bias [N, N, N, N m, N m, N m] in ft_sensor", length=6),
    Param("seed", -1, "noise seed; -1 = scenario seed", low=-1, high=2**31 - 1),
    Param(
        "tau_timeout", 0.5, "s of sim time without a valid tau before the safe command", low=1e-3, high=1e3
    ),
    Param(
        "wait_for_nodes",
        ["kinematic_cbf", "dynamic_cbf"],
        f"sim time starts once these nodes are discovered, {topics.TAU} and {topics.ZETA_R} have publishers, "
        f"each has announced on {topics.READY} that all its subscriptions matched a publisher, and 2 s "
        "passed (run_graph adds the recorder, so the bag holds every message from the first tick)",
    ),
    Param(
        "start_timeout", 30.0, "wall s after which time starts anyway (0: do not wait)", low=0.0, high=3600.0
    ),
    Param(
        "duration", 0.0, "sim s after which the simulator stops (0 = run until stopped)", low=0.0, high=1e6
    ),
    Param(
        "lockstep",
        False,
        "advance one control period only once the tau stamped for it has arrived (deterministic; with "
        "real_time_factor 0 as fast as the graph allows; the controllers run with compute_on_inputs)",
    ),
    Param(
        "lockstep_timeout",
        0.5,
        "lockstep: wall s to wait for a period's tau; then the period runs without it (flagged, the sim-time "
        "tau_timeout applies the safe command) and the simulator paces itself at real time until a tau "
        "for the current period arrives",
        low=1e-3,
        high=60.0,
    ),
    PARAMETER_SERVICES,
    Param(
        "hold_until_first_tau",
        True,
        "plant held at its initial state (sim time runs, as if held by a launch "
        "cradle) until the first valid tau arrives",
    ),
)

HELP = render_help(
    "simulator",
    "Integrate the UVMS plant of a scenario (true parameters, compliant plane, sea current) at a fixed\n"
    "physics step, paced to wall time; publish /clock (sim time) and the plant's outputs; apply "
    f"{topics.TAU}\n"
    "with a zero-order hold.",
    PARAMETERS,
    subscribes=(f"{topics.TAU} (uvms_msgs/GeneralizedForce)",),
    publishes=(
        f"{topics.CLOCK} (rosgraph_msgs/Clock)",
        f"{topics.JOINT_STATES} (sensor_msgs/JointState)",
        f"{topics.ODOM} (nav_msgs/Odometry, world_ned -> base_link_frd, body twist)",
        f"{topics.WRENCH} (geometry_msgs/WrenchStamped, frame ft_sensor, noisy)",
        f"{topics.CONTACT_TRUE} (uvms_msgs/ContactState, noise-free)",
        f"{topics.SIM_STATUS} (uvms_msgs/SimStatus; finished = true in the last one of a run)",
        f"{topics.DIAGNOSTICS} (diagnostic_msgs/DiagnosticArray, 1 Hz wall)",
    ),
    notes="Rates are decimations of the physics step; the defaults keep four Python nodes and the recorder\n"
    "within two cores; the state of a step is published before its /clock tick, so a controller tick at\n"
    "time t sees the state of time t.\n\n"
    "Pacing: sim time follows wall time x real_time_factor; when the machine is too busy to keep up,\n"
    "sim time slips (the real-time factor dips, the sim status says so) rather than racing to catch up\n"
    "(controllers on /clock may still skip ticks when they are late themselves; they flag it).\n\n"
    "Safe command: when no valid tau arrived for tau_timeout (and, with hold_until_first_tau false,\n"
    "before the first one), the simulator applies tau = 0 (thrusters and joint motors off, as a thruster\n"
    "watchdog would), logs it once per episode and sets safe_command_active in the sim status.\n\n"
    f"Topic names are relative to the node's namespace ({topics.DEFAULT_NAMESPACE} by default; "
    "-r __ns:=/NS moves it);\n"
    f"{topics.CLOCK} and {topics.DIAGNOSTICS} are global. Diagnostics (uvms_sim.simulator_diagnostics): "
    "ERROR while "
    "the safe command\nis applied, WARN for rejected or late tau, lockstep timeouts, sim-time slips and "
    "while waiting.",
)

# Deep history: a recorder that falls behind for a moment must not lose samples.
RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
# Wall seconds between "every awaited node is discovered" and the start of sim time, for DDS
# endpoint matching and discovery traffic to finish (controller stalls of ~0.3 s were seen about
# 2 s after start-up when time started after 0.5 s).
START_SETTLE_S = 2.0
# End of a run: wall s to wait for every subscriber to acknowledge the last samples (close())
ACK_TIMEOUT_S = 3.0


class Simulator(GraphNode):
    """Plant stepping in a 2 ms wall timer, catching up with several steps when behind."""

    def __init__(self):
        super().__init__("simulator", **NODE_OPTIONS)
        log = self.get_logger()
        p = declare_all(self, PARAMETERS)
        serve_parameters(self, p["parameter_services"])
        self.rtf_target = p["real_time_factor"]
        clock_hz, state_hz = p["clock_rate_hz"], p["state_rate_hz"]
        truth_hz, sensor_hz = p["truth_rate_hz"], p["sensor_rate_hz"]
        self.tau_timeout = p["tau_timeout"]
        self.start_timeout = p["start_timeout"]
        self.wait_for_nodes = p["wait_for_nodes"]
        self.duration = p["duration"]
        self.hold_until_first_tau = p["hold_until_first_tau"]
        self.lockstep = p["lockstep"]
        if self.rtf_target == 0.0 and not self.lockstep:
            raise ParameterValueError(
                "real_time_factor 0 (unpaced) needs lockstep:=true: an unpaced simulator without lockstep "
                "races ahead of the controllers, whose timers run on its clock"
            )
        self.lockstep_timeout = p["lockstep_timeout"]
        self.noise_args = (p["noise_ratio"], p["noise_abs"], p["seed"])
        self.sensor_bias = np.array(p["sensor_bias"], dtype=float)  # 6 finite numbers (declare_all)
        scenario, self.assembly = assemble_scenario_parameter(p["scenario"])
        self.scenario = scenario
        self.plant = build_plant(self.assembly)
        self.dt = float(self.plant.dt)
        self.dt_ns = int(round(self.dt * 1e9))
        if abs(self.dt_ns - self.dt * 1e9) > 1e-3:
            raise ParameterValueError(f"physics_dt {self.dt} s is not a whole number of nanoseconds")
        self.noise = self._build_noise()
        self.every_clock = max(1, int(round(1.0 / (clock_hz * self.dt))))
        self.every_state = max(1, int(round(1.0 / (state_hz * self.dt))))
        self.every_sensor = max(1, int(round(1.0 / (sensor_hz * self.dt))))
        self.every_truth = max(1, int(round(1.0 / (truth_hz * self.dt))))

        self.pub_clock = self.create_publisher(Clock, topics.CLOCK, RELIABLE)
        self.pub_joints = self.create_publisher(JointState, topics.JOINT_STATES, RELIABLE)
        self.pub_odom = self.create_publisher(Odometry, topics.ODOM, RELIABLE)
        self.pub_wrench = self.create_publisher(WrenchStamped, topics.WRENCH, RELIABLE)
        self.pub_contact = self.create_publisher(ContactState, topics.CONTACT_TRUE, RELIABLE)
        self.pub_status = self.create_publisher(SimStatus, topics.SIM_STATUS, RELIABLE)
        self.pub_applied = self.create_publisher(AppliedCommand, topics.APPLIED_COMMAND, RELIABLE)
        # what the plant applies: (AppliedCommand source, the tau's stamp ns or 0) and since when (ns)
        self.acting = (
            AppliedCommand.SOURCE_HELD if p["hold_until_first_tau"] else AppliedCommand.SOURCE_SAFE,
            0,
        )
        self.acting_since_ns = 0
        self.rate_limits = rate_limits(mc.N_DOF - 6)  # uvms_sim.plant_guard: beyond them it is diverging
        self.stop_reason = SimStatus.STOP_NONE
        # the newest tau only, free-running: with a deep queue the executor takes one sample per callback,
        # so a simulator that fell behind for a moment applied commands from a growing backlog (measured:
        # the actuation delay grew from 30 to 280 ms within 2 s beside a second graph, and the run diverged);
        # lockstep waits for each period's tau and keeps LOCKSTEP_DEPTH, as the controllers' inputs do
        tau_qos = QoSProfile(
            depth=LOCKSTEP_DEPTH if self.lockstep else 1, reliability=ReliabilityPolicy.RELIABLE
        )
        self.sub_tau = self.create_subscription(GeneralizedForce, topics.TAU, self._on_tau, tau_qos)
        self.ready_nodes = set()  # nodes that announced their subscriptions matched (start-up handshake)
        self.create_subscription(String, topics.READY, lambda m: self.ready_nodes.add(m.data), READY_QOS)

        self.tau = np.zeros(mc.N_DOF)
        self.tau_stamp_ns = None  # header stamp of the last accepted tau (lockstep matches it to a period)
        self.tick_steps = max(1, int(round(1.0 / (scenario.rates.controller_hz * self.dt))))
        self.tick_wait_since = None
        self.free_run = False  # lockstep: a period ran without its tau; paced until they match again
        self.lockstep_timeouts = 0
        self.exit_code = 0
        self.tau_time = None  # sim time of the last accepted tau
        self.safe_active = True
        self.rejected = 0
        self.slips = 0
        self.accepted_taus = 0  # valid tau since start (diagnostics: rate per window)
        self.diag_marks = (0, 0, 0, 0, 0.0)  # accepted, rejected, lockstep timeouts, slips, sim t
        self.steps = 0
        self.throttle = Throttle(2.0)
        self.started = False
        self.finished = False
        self.wall_created = time.monotonic()
        self.wall_start = None
        self.status_every = max(1, int(round(0.1 / self.dt)))
        self._rtf_mark = None
        self._last_tick_wall = None
        self._peers_ready_at = None
        if not self.lockstep:
            # Lockstep publishes the state of t = 0 when sim time starts, not before: a controller that
            # computed its first period from an early copy would not compute it again for the nodes (the
            # torque layer, the recorder) that matched later, and the run would wait for that period's tau.
            self._publish_all()
        # 2 ms wall ticks (about two physics steps each): half the executor overhead of a 1 ms timer;
        # a new tau is applied at most 2 ms after it arrives.
        self.timer = self.create_timer(0.002, self._tick)
        publish_diagnostics(self, self._diagnose)
        log.info(
            f"scenario {scenario.name!r} ({scenario.path}); physics dt {self.dt} s, "
            f"RTF target {self.rtf_target}, tau timeout {self.tau_timeout} s; "
            f"f(0) = {self.plant.f:.3f} N"
        )
        if scenario.k_outside_range:
            log.warn(
                f"true wall stiffness outside contact.k_range {scenario.contact.k_range.tolist()}: "
                "the controller runs outside its design interval (allow_k_outside_range)"
            )

    def _build_noise(self):
        """The run's F/T sensor (uvms_scenario.assembly.build_sensor), parameters overriding the scenario."""
        noise_ratio, noise_abs, seed = self.noise_args
        return build_sensor(
            self.scenario,
            None if noise_ratio < 0 else noise_ratio,
            None if noise_abs < 0 else noise_abs,
            None if seed < 0 else seed,
        )

    # ------------------------------------------------------------------ inputs
    def _on_tau(self, msg):
        try:
            tau = mc.checked_vector(list(msg.tau), mc.N_DOF, "tau")
        except mc.InputError as exc:
            self.rejected += 1
            if self.throttle.ready("bad_tau"):
                self.get_logger().warn(
                    f"rejected {self.sub_tau.topic_name} ({exc}); {self.rejected} rejected so far"
                )
            return
        self.tau = tau
        self.accepted_taus += 1
        self.tau_time = self.plant.t
        self.tau_stamp_ns = mc.stamp_to_ns(msg.header.stamp)
        if self.safe_active and self.started:
            self.get_logger().info(f"t = {self.plant.t:.3f} s: valid tau received, safe command off")
        self.safe_active = False
        if self.lockstep and self.started and self.rtf_target == 0.0 and not self.finished:
            self._lockstep_tick(time.monotonic())  # unpaced: advance as soon as the period's tau is in

    # ------------------------------------------------------------------ stepping
    def _tick(self):
        if self.finished:
            return
        now = time.monotonic()
        wall_dt = 0.0 if self._last_tick_wall is None else now - self._last_tick_wall
        self._last_tick_wall = now
        if not self.started:
            missing = self._missing_peers()
            if missing:
                self._peers_ready_at = None
            elif self._peers_ready_at is None:
                self._peers_ready_at = now
            settled = self._peers_ready_at is not None and now - self._peers_ready_at >= START_SETTLE_S
            if settled or now - self.wall_created > self.start_timeout:
                self.started = True
                self.wall_start = now
                self._rtf_mark = (now, self.plant.t)
                if self.lockstep:
                    self._publish_all()  # the state of t = 0: the first draw of the sensor noise
                    self.tick_wait_since = now
                self.get_logger().info(
                    "starting sim time"
                    + ("" if settled else f" after {self.start_timeout:.0f} s without {missing}")
                )
            else:
                self._publish_clock()
                return
        if self.lockstep:
            # the simulator's own stall is not the controllers' to answer in (uvms_sim.pacing)
            self.tick_wait_since += pacing.stalled_s(wall_dt)
            self._lockstep_tick(now)
            return
        if self.rtf_target > 0.0:
            # slip when behind, catch up at most MAX_CATCHUP x real time (uvms_sim.pacing)
            pace = pacing.free_run_pace(now, self.wall_start, self.plant.t, wall_dt, self.rtf_target, self.dt)
            self.wall_start = pace.wall_start
            self.slips += int(pace.slipped)
            n_steps = pace.n_steps
        else:
            n_steps = 10
        for _ in range(n_steps):
            self._step_once()
            if self.finished:
                break

    def _lockstep_tick(self, now):
        """Lockstep: run one control period once its tau (stamped with the period's start) is in, or,
        after lockstep_timeout wall s without it, without it (flagged); paced by real_time_factor."""
        if self.finished:
            return
        if self.rtf_target > 0.0 or self.free_run:
            rtf = self.rtf_target if self.rtf_target > 0.0 else 1.0
            pace = pacing.lockstep_pace(now, self.wall_start, self.plant.t, rtf)
            if pace.ahead:
                return  # ahead of the wall clock
            self.wall_start = pace.wall_start  # behind: slip, never burst
            self.slips += int(pace.slipped)
        if self.tau_stamp_ns == self.steps * self.dt_ns:
            if self.free_run:
                self.get_logger().info(f"t = {self.plant.t:.3f} s: lockstep resumed")
            self.free_run = False
        elif not self.free_run:
            if not pacing.lockstep_timed_out(now, self.tick_wait_since, self.lockstep_timeout):
                return  # wait for this period's tau
            self.free_run = True
            self.lockstep_timeouts += 1
            self.get_logger().warn(
                f"t = {self.plant.t:.3f} s: no tau for this period after {self.lockstep_timeout} s wall: "
                "running on without it (tau_timeout decides the safe command), paced at real time"
            )
        for _ in range(self.tick_steps):
            self._step_once()
            if self.finished:
                return
        self.tick_wait_since = time.monotonic()

    # Endpoints that must be discovered before sim time starts (node names are discovered before their
    # subscriptions: a recorder seen by name but not yet subscribed missed the first second of a fast
    # lockstep run): topic -> nodes of wait_for_nodes that subscribe to it.
    AWAITED_SUBSCRIPTIONS = {
        topics.ODOM: ("kinematic_cbf", "dynamic_cbf", "recorder"),
        topics.ZETA_R: ("dynamic_cbf", "recorder"),
        topics.TAU: ("recorder",),
        topics.KINEMATIC_STATUS: ("recorder",),
        topics.CONTROLLER_STATUS: ("recorder",),
    }

    def _missing_peers(self):
        """What must exist before sim time starts: the wait_for_nodes, the controller outputs, and the
        awaited nodes' subscriptions."""
        names = {n for n, ns in self.get_node_names_and_namespaces() if ns == self.get_namespace()}
        missing = [n for n in self.wait_for_nodes if n not in names]
        missing += [
            t for t in (topics.TAU, topics.ZETA_R) if self.wait_for_nodes and self.count_publishers(t) == 0
        ]
        missing += [f"{n} ready" for n in self.wait_for_nodes if n in names and n not in self.ready_nodes]
        for topic, nodes in self.AWAITED_SUBSCRIPTIONS.items():
            awaited = [n for n in nodes if n in self.wait_for_nodes]
            if awaited:
                subscribed = {
                    i.node_name
                    for i in self.get_subscriptions_info_by_topic(topic)
                    if i.node_namespace == self.get_namespace()
                }
                missing += [f"{n} on {topic}" for n in awaited if n not in subscribed]
        return missing

    def _step_once(self):
        age = None if self.tau_time is None else self.plant.t - self.tau_time
        if age is not None and age > self.tau_timeout and not self.safe_active:
            self.safe_active = True
            self.get_logger().warn(
                f"t = {self.plant.t:.3f} s: no valid tau for {age:.3f} s "
                f"(> tau_timeout {self.tau_timeout} s): applying safe command tau = 0"
            )
        tau = np.zeros(mc.N_DOF) if self.safe_active else self.tau
        if self.tau_time is None and self.hold_until_first_tau:
            acting = (AppliedCommand.SOURCE_HELD, 0)
        elif self.safe_active:
            acting = (AppliedCommand.SOURCE_SAFE, 0)
        else:
            acting = (AppliedCommand.SOURCE_COMMAND, self.tau_stamp_ns)
        if acting != self.acting:  # what the plant applies changes at this step (AppliedCommand)
            self.acting, self.acting_since_ns = acting, self.steps * self.dt_ns
        if acting[0] == AppliedCommand.SOURCE_HELD:
            self.plant.hold()  # time runs, the state stays at q0, zeta = 0
        else:
            self.plant.step(tau)
        self.steps += 1
        # plain floats: cheaper than numpy reductions, at every physics step
        diverging = divergence(self.plant.q.tolist(), self.plant.zeta.tolist(), self.rate_limits)
        if diverging is not None:
            self.get_logger().error(
                f"t = {self.plant.t:.3f} s: {diverging.describe()}; stopping the run (the bag holds it up "
                "to here)"
            )
            self.finished = True
            self.stop_reason = SimStatus.STOP_DIVERGING
            self.exit_code = 1
            self._publish_status()
            request_stop(self)
            return
        self._applied_tau = tau
        self._publish_all()
        if self.duration > 0.0 and self.plant.t >= self.duration - 0.5 * self.dt:
            self.finished = True
            self.stop_reason = SimStatus.STOP_DURATION
            self._publish_status()
            self.get_logger().info(f"duration {self.duration} s reached after {self.steps} steps")
            request_stop(self)

    # ------------------------------------------------------------------ diagnostics
    def _diagnose(self, window_s):
        """The last window's counts -> uvms_sim.simulator_diagnostics.diagnose_simulator (the decision)."""
        marks = (self.accepted_taus, self.rejected, self.lockstep_timeouts, self.slips, float(self.plant.t))
        before, self.diag_marks = self.diag_marks, marks
        taus, rejected, timeouts, slips, sim_advance = (now - then for now, then in zip(marks, before))
        return diagnose_simulator(
            SimulatorWindow(
                window_s=window_s,
                started=self.started,
                finished=self.finished,
                tau_received=self.tau_time is not None,
                safe_command_active=bool(self.safe_active),
                tau_age_s=float("inf") if self.tau_time is None else float(self.plant.t - self.tau_time),
                tau_timeout_s=self.tau_timeout,
                taus_in_window=taus,
                rejected_in_window=rejected,
                rejected_total=self.rejected,
                lockstep=self.lockstep,
                lockstep_timeouts_in_window=timeouts,
                lockstep_timeouts_total=self.lockstep_timeouts,
                slips_in_window=slips,
                sim_time_s=float(self.plant.t),
                sim_advance_s=sim_advance,
                real_time_factor_target=self.rtf_target,
            )
        )

    # ------------------------------------------------------------------ outputs
    def _sim_time_fields(self):
        # Stamps from the integer step count (not the accumulated float plant.t), so that sim time
        # lands exactly on the controllers' timer deadlines (10 ms = 10 steps, never 9.999 ms).
        ns = self.steps * self.dt_ns
        return ns // 1_000_000_000, ns % 1_000_000_000

    def _stamp(self, header, frame_id):
        header.stamp.sec, header.stamp.nanosec = self._sim_time_fields()
        header.frame_id = frame_id

    def _publish_clock(self):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = self._sim_time_fields()
        self.pub_clock.publish(msg)

    def _publish_all(self):
        # What the controllers' tick needs first (state, wrench, then the /clock tick that runs their timers),
        # the ground truth and the status after it: each publication costs the simulator 0.1-0.2 ms, and the
        # controllers' cycle waits for the /clock tick.
        k = self.steps
        if k % self.every_state == 0:
            self._publish_state()
        if k % self.every_sensor == 0:
            self._publish_wrench()
        if k % self.every_clock == 0:
            self._publish_clock()
        if k % self.every_truth == 0:
            self._publish_truth()
        if k % self.status_every == 0:
            self._publish_status()

    def _publish_state(self):
        applied = AppliedCommand()  # before the state: a controller taking the state has its report
        self._stamp(applied.header, mc.FRAME_BODY)
        applied.source = self.acting[0]
        mc.set_stamp(applied.command_stamp, self.acting[1])
        mc.set_stamp(applied.acting_since, self.acting_since_ns)
        self.pub_applied.publish(applied)
        q, zeta = self.plant.q, self.plant.zeta
        odom = Odometry()
        self._stamp(odom.header, mc.FRAME_WORLD)
        odom.child_frame_id = mc.FRAME_BODY
        p, o = odom.pose.pose.position, odom.pose.pose.orientation
        p.x, p.y, p.z = (float(v) for v in q[0:3])
        o.x, o.y, o.z, o.w = (float(v) for v in q[3:7])
        tl, ta = odom.twist.twist.linear, odom.twist.twist.angular
        tl.x, tl.y, tl.z = (float(v) for v in zeta[0:3])
        ta.x, ta.y, ta.z = (float(v) for v in zeta[3:6])
        self.pub_odom.publish(odom)

        js = JointState()
        self._stamp(js.header, mc.FRAME_BODY)
        js.name = list(mc.JOINT_NAMES)
        js.position = [float(v) for v in q[7:11]]
        js.velocity = [float(v) for v in zeta[6:10]]
        applied = getattr(self, "_applied_tau", np.zeros(mc.N_DOF))
        js.effort = [float(v) for v in applied[6:10]]
        self.pub_joints.publish(js)

    def _publish_truth(self):
        cs = ContactState()
        self._stamp(cs.header, mc.FRAME_WORLD)
        chi = float(self.assembly.contact.deformation(self.plant.p_e_I))
        cs.f, cs.chi, cs.in_contact = float(self.plant.f), chi, bool(chi > 0.0)
        cs.wrench_world = [float(v) for v in self.plant.lambda_I]
        cs.tool_position_world = [float(v) for v in self.plant.p_e_I]
        self.pub_contact.publish(cs)

    def _publish_wrench(self):
        a = self.assembly
        true_S = true_wrench_in_sensor(a.model_true, a.contact, self.plant.q, self.plant.lambda_I)
        measured_S = self.noise(true_S) + self.sensor_bias
        msg = WrenchStamped()
        self._stamp(msg.header, mc.FRAME_SENSOR)
        mc.fill_wrench(msg, measured_S)
        self.pub_wrench.publish(msg)

    def close(self):
        """At the end of a run (duration reached), wait up to ACK_TIMEOUT_S wall for every subscriber to
        acknowledge the last samples: a reliable writer drops what is unacknowledged when it is destroyed,
        so a recorder lagging behind (niced, on a busy machine) lost the run's last states. Not after
        Ctrl-C / SIGTERM (the context is shut down by then)."""
        if not self.finished or not self.context.ok():
            return
        deadline = time.monotonic() + ACK_TIMEOUT_S
        for pub in self.publishers:
            left = deadline - time.monotonic()
            if left <= 0.0 or not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
                self.get_logger().warn(
                    f"{pub.topic_name}: not every subscriber acknowledged the last samples within "
                    f"{ACK_TIMEOUT_S} s; they may miss the end of the run"
                )
                return

    def _publish_status(self):
        msg = SimStatus()
        self._stamp(msg.header, mc.FRAME_WORLD)
        now = time.monotonic()
        if self._rtf_mark is not None and now > self._rtf_mark[0]:
            msg.real_time_factor = (self.plant.t - self._rtf_mark[1]) / (now - self._rtf_mark[0])
            self._rtf_mark = (now, self.plant.t)
        msg.real_time_factor_target = float(self.rtf_target)
        msg.steps = int(self.steps)
        msg.physics_dt = self.dt
        msg.tau_age = float("inf") if self.tau_time is None else float(self.plant.t - self.tau_time)
        msg.safe_command_active = bool(self.safe_active)
        msg.rejected_tau = int(self.rejected)
        msg.finished = bool(self.finished)
        msg.lockstep = bool(self.lockstep)
        msg.lockstep_timeouts = int(self.lockstep_timeouts)
        msg.k_outside_range = bool(self.scenario.k_outside_range)
        msg.stop_reason = self.stop_reason
        msg.message = {
            SimStatus.STOP_DURATION: "duration reached",
            SimStatus.STOP_DIVERGING: "stopped: the plant was diverging",
        }.get(self.stop_reason, "safe command (tau = 0)" if self.safe_active else "ok")
        if self.slips and not self.finished:
            msg.message += f"; sim time slipped {self.slips} time(s) (machine busy)"
        self.pub_status.publish(msg)


def main(args=None):
    return run_node(Simulator, HELP, args)


if __name__ == "__main__":
    raise SystemExit(main())
