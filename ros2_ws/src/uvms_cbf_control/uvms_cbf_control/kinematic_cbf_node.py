"""kinematic_cbf: the paper's kinematic safety layer (Lemma 1 + redundancy resolution) as a node.

Each tick (scenario rates.kinematic_hz, on sim time in the graph) it calls ControllerCore.kinematic_step
with the newest valid state and F/T wrench and publishes zeta_r, zeta_r_dot, x_dot* and a status.
"""
import time

from uvms_msgs.msg import KinematicStatus, ReferenceVelocity

from uvms_cbf_control import msg_conversions as mc
from uvms_cbf_control.controller_node_common import (COMMON_PARAMETERS_HELP, RELIABLE,
                                                     ControllerNode)
from uvms_cbf_control.errors import barrier_scales, soft_min_barrier
from uvms_cbf_control.node_runtime import run_node

HELP = f"""usage: kinematic_cbf [--help] [--ros-args -p NAME:=VALUE ...]

Kinematic CBF layer: errors e (paper eq. eq8), ZCBF filter (Lemma 1, design.md 3.2) and redundancy
resolution zeta_r = J# x_dot* + (I - J# J) zeta_0 (paper eq. jointtask), at the scenario's kinematic rate.

subscribes: /uvms/odom, /uvms/joint_states, /uvms/wrench
publishes:  /uvms/zeta_r (uvms_msgs/ReferenceVelocity), /uvms/kinematic_status (uvms_msgs/KinematicStatus)

parameters:
{COMMON_PARAMETERS_HELP}

Inputs that are non-finite, wrongly sized or in the wrong frame are rejected (throttled warning,
counted); if an input is missing or stale the layer publishes its hold output (zeta_r = 0) with
inputs_ok = false and the reason in the status message.
"""


class KinematicCBFNode(ControllerNode):
    def __init__(self):
        super().__init__('kinematic_cbf', 'kinematic_hz')
        self.pub_ref = self.create_publisher(ReferenceVelocity, '/uvms/zeta_r', RELIABLE)
        self.pub_status = self.create_publisher(KinematicStatus, '/uvms/kinematic_status', RELIABLE)
        sc = self.scenario
        self.scales = barrier_scales(sc.M_lo, sc.M_hi)
        self.get_logger().info(f'kinematic CBF {"on" if self.switches["kinematic_cbf"] else "OFF"} '
                               f'at {self.rate_hz:g} Hz, scenario {sc.name!r}')

    def control_step(self, now_s, wall0):
        snap = self.inputs.snapshot(now_s)
        if snap.q is None:
            if self.throttle.ready('waiting'):
                self.get_logger().info(snap.problem)
            return
        wrench_S = snap.wrench_S
        if snap.problem:
            wrench_S = wrench_S * float('nan')   # the core's flagged hold path (zeta_r = 0)
            if self.throttle.ready('stale'):
                self.get_logger().warn(snap.problem)
        out = self.core.kinematic_step(now_s, snap.q, snap.zeta, wrench_S)
        self.publish(out, snap, time.perf_counter() - wall0)

    def publish(self, out, snap, compute_time):
        stamp = self.get_clock().now().to_msg()
        problem = snap.problem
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
        st.odom_stamp, st.joints_stamp = snap.stamps['odom'], snap.stamps['joints']
        st.wrench_stamp = snap.stamps['wrench']
        st.error_names = ['f', 'y', 'z', 'o1', 'o2', 'o3']
        st.e = [float(v) for v in out.e]
        st.e_dot = [float(v) for v in out.e_dot_star]
        st.e_lower = [float(v) for v in sc.M_lo]
        st.e_upper = [float(v) for v in sc.M_hi]
        st.b = [float(v) for v in out.b]
        st.b_scaled = [float(v) for v in out.b / self.scales]
        b_k, _ = soft_min_barrier(out.e, sc.M_lo, sc.M_hi, self.core.dyn.eta, self.scales)
        st.b_k = float(b_k)
        st.active = [bool(v) for v in out.active]
        st.f_measured = float(out.f_used)
        st.f_desired = float(sc.reference(out.t)[0])
        st.chi_hat = float(self.core.kin.law.chi_from_force(max(out.f_used, 0.0))) \
            if out.f_used == out.f_used else float('nan')
        st.dphi_hat = float(out.dphi_hat)
        st.task_residual = float(out.residual)
        st.rejected_inputs = self.rejected_total()
        st.cycle, self.cycle = self.cycle, self.cycle + 1
        st.inputs_ok = not problem and bool(out.ok)
        st.message = problem or out.status
        st.compute_time = float(compute_time)
        self.pub_status.publish(st)


def main(args=None):
    return run_node(KinematicCBFNode, HELP, args)


if __name__ == '__main__':
    raise SystemExit(main())
