"""dynamic_cbf: the paper's 100 Hz torque layer (Theorem 1: velocity CBF + energy CBF QP, OSQP).

Each tick of a timer on the node's clock (sim time in the graph; scenario rates.controller_hz) it
calls ControllerCore.torque_step with the newest valid state, F/T wrench and zeta_r, and publishes
tau and a ControllerStatus with the QP's status, slack, iterations, solve time and its own period.
"""
import time
from types import SimpleNamespace

import numpy as np
from uvms_msgs.msg import ControllerStatus, GeneralizedForce, ReferenceVelocity

from uvms_cbf_control import msg_conversions as mc
from uvms_cbf_control.controller_node_common import (COMMON_PARAMETERS_HELP, RELIABLE,
                                                     ControllerNode)
from uvms_cbf_control.dynamic_cbf import ROW_NAMES
from uvms_cbf_control.errors import barriers
from uvms_cbf_control.node_runtime import run_node

HELP = f"""usage: dynamic_cbf [--help] [--ros-args -p NAME:=VALUE ...]

Dynamic CBF torque layer: tau = argmin ||tau - tau_des||^2 subject to the velocity-CBF and energy-CBF
rows (paper Theorem 1, design.md 3.4-3.6), one persistent OSQP problem, at the scenario's
controller rate (100 Hz).

subscribes: /uvms/odom, /uvms/joint_states, /uvms/wrench, /uvms/zeta_r
publishes:  /uvms/tau (uvms_msgs/GeneralizedForce), /uvms/controller_status (uvms_msgs/ControllerStatus)

parameters:
{COMMON_PARAMETERS_HELP}

A non-finite or wrongly sized input is rejected and never used; with a missing zeta_r the node waits,
with a stale one it tracks zeta_r = 0; a failed QP or stale state gives the core's documented
fallback tau (status qp_ok = false, message says why).
"""


class DynamicCBFNode(ControllerNode):
    def __init__(self):
        super().__init__('dynamic_cbf', 'controller_hz')
        self.pub_tau = self.create_publisher(GeneralizedForce, '/uvms/tau', RELIABLE)
        self.pub_status = self.create_publisher(ControllerStatus, '/uvms/controller_status', RELIABLE)
        self.create_subscription(ReferenceVelocity, '/uvms/zeta_r', self._on_zeta_r, RELIABLE)
        self.reference = None        # (stamp_s, zeta_r, zeta_r_dot, stamp_msg)
        self.rejected_reference = 0
        sc = self.scenario
        self.get_logger().info(
            f'torque QP at {self.rate_hz:g} Hz; velocity CBF '
            f'{"on" if self.switches["velocity_cbf"] else "OFF"}, energy CBF '
            f'{"on" if self.switches["energy_cbf"] else "OFF"}, scenario {sc.name!r}')

    def _on_zeta_r(self, msg):
        try:
            zeta_r = mc.vector_field(msg.zeta_r, mc.N_DOF, 'zeta_r')
            zeta_r_dot = mc.vector_field(msg.zeta_r_dot, mc.N_DOF, 'zeta_r_dot')
        except mc.InputError as exc:
            self.rejected_reference += 1
            if self.throttle.ready('zeta_r'):
                self.get_logger().warn(f'rejected /uvms/zeta_r ({exc}); '
                                       f'{self.rejected_reference} rejected so far')
            return
        self.reference = (mc.stamp_to_sec(msg.header.stamp), zeta_r, zeta_r_dot, msg.header.stamp)

    def control_step(self, now_s, wall0):
        snap = self.inputs.snapshot(now_s)
        if snap.q is None or self.reference is None:
            if self.throttle.ready('waiting'):
                self.get_logger().info(snap.problem or 'waiting for /uvms/zeta_r')
            return
        q, zeta, wrench_S, problem = snap.q, snap.zeta, snap.wrench_S, snap.problem
        ref_age = now_s - self.reference[0]
        zeta_r, zeta_r_dot = self.reference[1], self.reference[2]
        if ref_age > self.stale_timeout + 1.0 / self.scenario.rates['kinematic_hz']:
            problem = (problem + '; ' if problem else '') + f'stale zeta_r {ref_age:.3f} s old'
            zeta_r, zeta_r_dot = np.zeros(mc.N_DOF), np.zeros(mc.N_DOF)
        if problem.startswith('stale input'):
            wrench_S = wrench_S * float('nan')   # the core's flagged fallback path
        if problem and self.throttle.ready('stale'):
            self.get_logger().warn(problem)
        kin = SimpleNamespace(zeta_r=zeta_r, zeta_r_dot=zeta_r_dot)
        res = self.core.torque_step(now_s, q, zeta, wrench_S, kin)
        compute_time = time.perf_counter() - wall0
        self.publish(res, snap.stamps, problem, compute_time)

    def publish(self, res, stamps, problem, compute_time):
        stamp = self.get_clock().now().to_msg()
        out = GeneralizedForce()
        out.header.stamp = stamp
        out.header.frame_id = mc.FRAME_BODY
        out.dof_names = list(mc.TAU_NAMES)
        out.tau = [float(v) for v in res.tau]
        out.source_stamp = stamps['wrench']
        self.pub_tau.publish(out)

        sc = self.scenario
        st = ControllerStatus()
        st.header.stamp = stamp
        st.header.frame_id = mc.FRAME_BODY
        st.odom_stamp, st.joints_stamp = stamps['odom'], stamps['joints']
        st.wrench_stamp, st.reference_stamp = stamps['wrench'], self.reference[3]
        st.e = [float(v) for v in res.e]
        st.e_lower = [float(v) for v in sc.M_lo]
        st.e_upper = [float(v) for v in sc.M_hi]
        st.b = [float(v) for v in barriers(np.asarray(res.e), sc.M_lo, sc.M_hi)]
        st.b_k, st.b_d, st.b_v = float(res.b_k), float(res.b_d), float(res.b_v)
        st.xi = [float(v) for v in res.xi]
        st.qp_status, st.qp_ok = str(res.status), bool(res.ok)
        st.constraint_names = list(ROW_NAMES)
        st.slack = [float(v) for v in res.slack]
        st.active = [name in res.active for name in ROW_NAMES]
        st.residual = float(res.residual)
        st.iterations = int(res.iterations)
        st.solve_time = float(res.solve_time_s)
        st.compute_time = float(compute_time)
        st.period = float(self.period)
        st.kinematic_cbf_enabled = bool(self.switches['kinematic_cbf'])
        st.velocity_cbf_enabled = bool(self.switches['velocity_cbf'])
        st.energy_cbf_enabled = bool(self.switches['energy_cbf'])
        st.rejected_inputs = self.rejected_total() + self.rejected_reference
        st.cycle, self.cycle = self.cycle, self.cycle + 1
        st.inputs_ok = not problem
        st.message = problem or res.status
        self.pub_status.publish(st)


def main(args=None):
    return run_node(DynamicCBFNode, HELP, args)


if __name__ == '__main__':
    raise SystemExit(main())
