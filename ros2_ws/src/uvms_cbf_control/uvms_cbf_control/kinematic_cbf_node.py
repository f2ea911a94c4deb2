"""kinematic_cbf: the paper's kinematic safety layer (Lemma 1 + redundancy resolution) as a node.

Each tick (scenario rates.kinematic_hz, on sim time in the graph) it calls ControllerCore.kinematic_step
with the newest valid state and F/T wrench and their age, and publishes zeta_r, zeta_r_dot, x_dot* and a
status whose `status` field carries the core's decision.
"""

import time

from uvms_cbf_control.controller_node_common import PARAMETERS, RELIABLE, USE_SIM_TIME_NOTE, ControllerNode
from uvms_cbf_control.status import ControlStatus
from uvms_msgs.msg import KinematicStatus, ReferenceVelocity
from uvms_ros_common import msg_conversions as mc
from uvms_ros_common import topics
from uvms_ros_common.node_runtime import announce_ready_when_matched, run_node
from uvms_ros_common.parameter_schema import render_help
from uvms_scenario.task import ERROR_NAMES

HELP = render_help(
    "kinematic_cbf",
    "Kinematic CBF layer: errors e (paper eq. (8)), ZCBF filter (Lemma 1, derivation note D5) and\n"
    "redundancy "
    "resolution zeta_r = J# x_dot* + (I - J# J) zeta_0 (paper eq. (20)), at the scenario's "
    "kinematic rate.",
    PARAMETERS,
    subscribes=(topics.ODOM, topics.JOINT_STATES, topics.WRENCH),
    publishes=(
        f"{topics.ZETA_R} (uvms_msgs/ReferenceVelocity)",
        f"{topics.KINEMATIC_STATUS} (uvms_msgs/KinematicStatus)",
        f"{topics.DIAGNOSTICS} (diagnostic_msgs/DiagnosticArray, 1 Hz wall)",
    ),
    notes=USE_SIM_TIME_NOTE
    + "\n\nInputs that are non-finite, wrongly sized or in the wrong frame are rejected (throttled warning,\n"
    "counted); while an input is missing the node waits; when the state is stale the core holds its\n"
    "last zeta_r (status STALE_STATE).",
)


class KinematicCBFNode(ControllerNode):
    def __init__(self):
        super().__init__("kinematic_cbf", "kinematic_hz")
        self.pub_ref = self.create_publisher(ReferenceVelocity, topics.ZETA_R, RELIABLE)
        self.pub_status = self.create_publisher(KinematicStatus, topics.KINEMATIC_STATUS, RELIABLE)
        announce_ready_when_matched(self, self.input_subscriptions)
        self.get_logger().info(
            f"kinematic CBF {'on' if self.switches.kinematic_cbf else 'OFF'} "
            f"at {self.rate_hz:g} Hz, scenario {self.scenario.name!r}"
        )

    def control_step(self, now_ns, wall0):
        now_s = now_ns * 1e-9
        snap = self.inputs.snapshot(now_ns)
        if snap is None:
            self.wait_message(self.inputs.missing())
            return
        out = self.core.kinematic_step(now_s, snap.q, snap.zeta, snap.wrench_S, snap.state_age_s)
        self.cycle_window.record(now_s, out.status, snap.state_age_s, uncertified=int(out.uncertified))
        if out.status is not ControlStatus.OK and self.throttle.ready("degraded"):
            self.get_logger().warn(f"{out.status.name}: state {snap.state_age_s:.3f} s old")
        self.publish(out, snap, now_ns, time.perf_counter() - wall0)

    def publish(self, out, snap, now_ns, compute_time):
        stamp = self.stamp_msg(now_ns)
        ref = ReferenceVelocity()
        ref.header.stamp = stamp
        ref.header.frame_id = mc.FRAME_BODY
        ref.dof_names = list(mc.ZETA_NAMES)
        ref.zeta_r = [float(v) for v in out.zeta_r]
        ref.zeta_r_dot = [float(v) for v in out.zeta_r_dot]
        ref.x_dot_star = [float(v) for v in out.x_dot_star_I]
        self.pub_ref.publish(ref)

        sc = self.scenario
        st = KinematicStatus()
        st.header.stamp = stamp
        st.header.frame_id = mc.FRAME_WORLD
        st.odom_stamp, st.joints_stamp = snap.stamps["odom"], snap.stamps["joints"]
        st.wrench_stamp = snap.stamps["wrench"]
        st.error_names = list(ERROR_NAMES)
        st.e = [float(v) for v in out.e]
        st.e_dot = [float(v) for v in out.e_dot_star]
        st.e_lower = [float(v) for v in sc.M_lo]
        st.e_upper = [float(v) for v in sc.M_hi]
        st.b = [float(v) for v in out.b]
        st.b_scaled = [float(v) for v in out.b_scaled]
        st.b_k = float(out.b_k)
        st.active = [bool(v) for v in out.active]
        st.f_measured = float(out.f_used)
        st.f_desired = float(out.f_d)
        st.chi_hat = float(out.chi_hat)
        st.dphi_hat = float(out.dphi_hat)
        st.task_residual = float(out.residual)
        st.rejected_inputs = self.rejected_total()
        st.cycle, self.cycle = self.cycle, self.cycle + 1
        st.status = int(out.status)
        st.state_age = float(snap.state_age_s)
        st.stale_timeout = float(self.stale_timeout)
        st.inputs_ok = out.status is ControlStatus.OK
        st.message = "ok" if st.inputs_ok else f"{out.status.name}: state {snap.state_age_s:.3f} s old"
        st.message += self.missed_note()
        st.compute_time = float(compute_time)
        st.certified, st.uncertified = not out.uncertified, int(out.uncertified)
        st.force_estimate, st.force_bound = float(out.f_used), float(out.force_bound)
        self.pub_status.publish(st)


def main(args=None):
    return run_node(KinematicCBFNode, HELP, args)


if __name__ == "__main__":
    raise SystemExit(main())
