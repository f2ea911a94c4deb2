"""dynamic_cbf: the paper's 100 Hz torque layer (Theorem 1: velocity CBF + energy CBF QP, OSQP).

Each tick of a timer on the node's clock (sim time in the graph; scenario rates.controller_hz) it
calls ControllerCore.torque_step with the newest valid state, F/T wrench and zeta_r and their ages, and
publishes tau and a ControllerStatus whose `status` field carries the core's decision, with the QP's
status, slack, iterations, solve time and the node's own period.
"""

import time
from math import nan

from rclpy.qos import QoSProfile, ReliabilityPolicy

from uvms_cbf_control.controller_node_common import (
    PARAMETERS,
    RELIABLE,
    USE_SIM_TIME_NOTE,
    ControllerNode,
)
from uvms_cbf_control.errors import barriers
from uvms_cbf_control.status import INPUT_PROBLEMS, ControlStatus
from uvms_msgs.msg import AppliedCommand, ControllerStatus, GeneralizedForce, ReferenceVelocity
from uvms_ros_common import msg_conversions as mc
from uvms_ros_common import topics
from uvms_ros_common.node_runtime import announce_ready_when_matched, run_node
from uvms_ros_common.parameter_schema import render_help
from uvms_scenario.scenario import RowSet

# Every report counts (each names a command that started acting): a short reliable history, not the
# newest only as for the state
EVERY_REPORT = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE)

HELP = render_help(
    "dynamic_cbf",
    "Dynamic CBF torque layer: tau = argmin ||tau - tau_des||^2 subject to the velocity-CBF and energy-CBF\n"
    "rows (paper Theorem 1, derivation note D7, D9, D13), one persistent OSQP problem, at the scenario's\n"
    "controller "
    "rate (100 Hz).",
    PARAMETERS,
    subscribes=(topics.ODOM, topics.JOINT_STATES, topics.WRENCH, topics.ZETA_R, topics.APPLIED_COMMAND),
    publishes=(
        f"{topics.TAU} (uvms_msgs/GeneralizedForce)",
        f"{topics.CONTROLLER_STATUS} (uvms_msgs/ControllerStatus)",
        f"{topics.DIAGNOSTICS} (diagnostic_msgs/DiagnosticArray, 1 Hz wall)",
    ),
    notes=USE_SIM_TIME_NOTE
    + "\n\nA non-finite or wrongly sized input is rejected and never used; while an input "
    "or zeta_r is missing\nthe node waits. The core decides the rest (status field): a stale zeta_r -> track "
    "zeta_r = 0\n(STALE_REFERENCE), a stale state -> previous tau (STALE_STATE), a failed QP -> the "
    "documented\n"
    "fallback tau (QP_FAILED).",
)


class DynamicCBFNode(ControllerNode):
    def __init__(self):
        super().__init__("dynamic_cbf", "controller_hz")
        self.pub_tau = self.create_publisher(GeneralizedForce, topics.TAU, RELIABLE)
        self.pub_status = self.create_publisher(ControllerStatus, topics.CONTROLLER_STATUS, RELIABLE)
        self.sub_zeta_r = self.create_subscription(
            ReferenceVelocity, topics.ZETA_R, self._on_zeta_r, self.input_qos
        )
        self.input_subscriptions.append(self.sub_zeta_r)
        self.rejected_applied = 0
        if not self.compute_on_inputs:  # free-running: the plant's reports of what acts (D32)
            self.sub_applied = self.create_subscription(
                AppliedCommand, topics.APPLIED_COMMAND, self._on_applied, EVERY_REPORT
            )
        announce_ready_when_matched(self, self.input_subscriptions)
        self.reference = None  # (stamp_s, zeta_r, zeta_r_dot, stamp_msg)
        self.rejected_reference = 0
        sw = self.switches
        self.get_logger().info(
            f"torque QP at {self.rate_hz:g} Hz; velocity CBF {'on' if sw.velocity_cbf else 'OFF'}, "
            "energy CBF "
            f"{'on' if sw.energy_cbf else 'OFF'}, scenario {self.scenario.name!r}"
        )

    def _on_zeta_r(self, msg):
        try:
            zeta_r = mc.vector_field(msg.zeta_r, mc.N_DOF, "zeta_r")
            zeta_r_dot = mc.vector_field(msg.zeta_r_dot, mc.N_DOF, "zeta_r_dot")
        except mc.InputError as exc:
            self.rejected_reference += 1
            if self.throttle.ready("zeta_r"):
                self.get_logger().warn(
                    f"rejected {self.sub_zeta_r.topic_name} ({exc}); "
                    f"{self.rejected_reference} rejected so far"
                )
            return
        self.reference = (mc.stamp_to_ns(msg.header.stamp), zeta_r, zeta_r_dot, msg.header.stamp)
        if self.compute_on_inputs:
            self.maybe_compute()

    def _on_applied(self, msg):
        try:
            report = mc.applied_command_from_msg(msg)
        except mc.InputError as exc:
            self.rejected_applied += 1
            if self.throttle.ready("applied"):
                self.get_logger().warn(
                    f"rejected {self.sub_applied.topic_name} ({exc}); {self.rejected_applied} rejected so far"
                )
            return
        self.core.actuation_report(*report)

    def rejected_total(self):
        """Input messages rejected since start: plant inputs, zeta_r and the plant's actuation reports."""
        return super().rejected_total() + self.rejected_reference + self.rejected_applied

    def ready_stamp_ns(self):
        ns = self.inputs.common_stamp_ns()
        return ns if ns is not None and self.reference is not None and self.reference[0] == ns else None

    def control_step(self, now_ns, wall0):
        now_s = now_ns * 1e-9
        snap = self.inputs.snapshot(now_ns)
        if snap is None or self.reference is None:
            self.wait_message(self.inputs.missing() + ([] if self.reference else ["zeta_r"]))
            return
        reference_age = mc.age_s(now_ns, self.reference[0])
        res = self.core.torque_step(
            now_s,
            snap.q,
            snap.zeta,
            snap.wrench_S,
            self.reference[1],
            self.reference[2],
            state_age_s=snap.state_age_s,
            reference_age_s=reference_age,
            late=self.missed > 0,
        )
        compute_time = time.perf_counter() - wall0
        self.cycle_window.record(
            now_s,
            res.status,
            snap.state_age_s,
            reference_age,
            res.solve_time_s,
            res.slack,
            int(res.degraded),
            int(res.uncertified),
        )
        if res.status not in (ControlStatus.OK, ControlStatus.QP_RELAXED) and self.throttle.ready("degraded"):
            self.get_logger().warn(self.describe(res, snap.state_age_s, reference_age))
        self.publish(res, snap, reference_age, now_ns, compute_time)

    @staticmethod
    def describe(res, state_age, reference_age):
        return (
            f"{res.status.name} ({res.qp_status}); state {state_age:.3f} s, zeta_r {reference_age:.3f} s old"
        )

    def publish(self, res, snap, reference_age, now_ns, compute_time):
        stamp = self.stamp_msg(now_ns)
        out = GeneralizedForce()
        out.header.stamp = stamp
        out.header.frame_id = mc.FRAME_BODY
        out.dof_names = list(mc.TAU_NAMES)
        out.tau = [float(v) for v in res.tau]
        out.source_stamp = snap.stamps["wrench"]
        published_ns = time.time_ns()  # the system clock the wrench's source timestamp was taken on
        self.pub_tau.publish(out)

        sc = self.scenario
        sw = self.switches
        st = ControllerStatus()
        st.header.stamp = stamp
        st.header.frame_id = mc.FRAME_BODY
        st.odom_stamp, st.joints_stamp = snap.stamps["odom"], snap.stamps["joints"]
        st.wrench_stamp, st.reference_stamp = snap.stamps["wrench"], self.reference[3]
        st.e = [float(v) for v in res.e]
        st.e_lower = [float(v) for v in sc.M_lo]
        st.e_upper = [float(v) for v in sc.M_hi]
        st.b = [float(v) for v in barriers(res.e, sc.M_lo, sc.M_hi)]
        st.b_k, st.b_d, st.b_v = float(res.b_k), float(res.b_d), float(res.b_v)
        st.xi = [float(v) for v in res.xi]
        st.qp_status, st.qp_ok = str(res.qp_status), bool(res.ok)
        names = self.core.dyn.row_names
        st.constraint_names = list(names)
        st.slack = [float(v) for v in res.slack]
        st.degraded_mode = int(res.degraded)
        st.prioritized_rows = self.core.dyn.row_set is RowSet.PRIORITIZED
        if res.margin_capped is not None:
            st.velocity_margin_capped = [bool(v) for v in res.margin_capped]
        # one per generalised velocity, zeros when no estimate is made (the message's documented default)
        st.delta_hat = [0.0] * len(out.tau) if res.delta_hat is None else [float(v) for v in res.delta_hat]
        st.disturbance_observer_enabled = self.core.dyn.observer is not None
        st.active = [name in res.active for name in names]
        st.residual = float(res.residual)
        st.iterations = int(res.iterations)
        st.solve_time = float(res.solve_time_s)
        st.compute_time = float(compute_time)
        st.period = float(self.period)
        st.e2e_latency = mc.e2e_latency_s(snap.wrench_sent_ns, published_ns)
        st.kinematic_cbf_enabled = bool(sw.kinematic_cbf)
        st.velocity_cbf_enabled = bool(sw.velocity_cbf)
        st.energy_cbf_enabled = bool(sw.energy_cbf)
        st.rejected_inputs = self.rejected_total()
        st.cycle, self.cycle = self.cycle, self.cycle + 1
        st.status = int(res.status)
        st.state_age = float(snap.state_age_s)
        st.stale_timeout = float(self.stale_timeout)
        st.reference_age = float(reference_age)
        st.inputs_ok = res.status not in INPUT_PROBLEMS
        st.message = (
            "ok" if res.status is ControlStatus.OK else self.describe(res, snap.state_age_s, reference_age)
        ) + self.missed_note()
        st.certified, st.uncertified = res.certified, int(res.uncertified)
        st.force_estimate, st.force_bound = float(res.force_estimate), float(res.force_bound)
        if res.disturbance_bound is not None:
            st.disturbance_bound = [float(v) for v in res.disturbance_bound]
        d = res.delay
        st.lead_lo, st.lead_hi, st.hold = (nan, nan, nan) if d is None else (d.lead_lo, d.lead_hi, d.hold)
        self.pub_status.publish(st)


def main(args=None):
    return run_node(DynamicCBFNode, HELP, args)


if __name__ == "__main__":
    raise SystemExit(main())
