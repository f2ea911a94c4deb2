"""Dynamic safety layer: torque QP with velocity and energy CBF rows (paper Theorem 1), pure numpy + OSQP.

Dynamics (paper eq. (7)):  M zeta_dot + c + d + g + J^T lambda_I + delta = tau,  h := c + d + g.

tau_des (stabilising tracking law for zeta_r, computed torque on the NOMINAL model, measured lambda):
  tau_des = M (zeta_r_dot - K_v (zeta - zeta_r) - K_i sigma) + h + J^T lambda_I,
  sigma = int (zeta - zeta_r) dt (clamped to |sigma_i| <= sigma_max, reset with reset()).
  [ours] The integral term rejects the unmodelled, slowly varying current drag and the nominal/true
  parameter mismatch (buoyancy); without it the steady velocity error M^-1 delta / K_v drifts the task.

Velocity CBF (paper eqs. (24), (32b); derivation note D7 keeps zeta_r_dot):
  xi = rho^-1 (zeta - zeta_r), b_v = 1/2 (1 - ||xi||^2), w = M^-1 rho^-1 xi
  b_v_dot = -w^T tau + w^T (h + J^T lambda) + w^T delta + (rho^-1 xi)^T zeta_r_dot
  row:  -w^T tau >= -a_v b_v - w^T (h + J^T lambda) + delta_bar^T |w| - (rho^-1 xi)^T zeta_r_dot
  Robust term: per-DOF bound |delta_i| <= delta_bar_i, worst case w^T delta >= -delta_bar^T |w| [ours;
  deviation from paper eq. (26)'s scalar delta_bar ||w||]: a scalar bound sized for the vehicle
  (N) applied to the arm joints (inertia ~1e-2 kg m^2, where M^-1 is large) makes the row demand
  N m-level corrective torques on the arm at ANY velocity error, which at 100 Hz destabilises the arm.

Energy CBF (paper eqs. (30), (32a); derivation note D9, D10, D12):
  b_k = soft-min over SCALED b_i (errors.soft_min_barrier, eta >= 50), b_d = -1/2 zeta^T M zeta + gamma_d b_k
  b_d_dot = -zeta^T tau + zeta^T d + g^T zeta + lambda^T J zeta + zeta^T delta + gamma_d b_k_dot
            (zeta^T (1/2 M_dot - C) zeta = 0; d = D zeta from the model, contact and dissipation kept)
  row:  -zeta^T tau >= -a_d b_d - zeta^T d - g^T zeta - lambda^T J zeta + delta_bar^T |zeta| -
      gamma_d b_k_dot_worst
  b_k_dot = grad_e b_k . e_dot(q, zeta, t), same error-rate map as the kinematic layer; the unknown
  Phi' enters as the worst case over [dPhi_lo, dPhi_hi] (derivation note D11).

QP (paper Theorem 1, derivation note D13, D17): decision z, tau = G z
  * actuator limits off: z = tau (10,), G = I
  * actuator limits on : z = [tau (10,), y (2,)], thrust f = B^+ tau_B + N_B y (N_B spans null(B)),
    f_min <= f <= f_max, |tau_m| <= joint_effort_max: the vehicle wrench limits are exact (tau_B = B f
    for the reported f), no polytope approximation. Parametrising by tau keeps P diagonal (an earlier
    f-parametrisation with P = B^T B + eps I made OSQP hit max_iter).
  min ||tau - tau_des||_W^2 + eps_y ||y||^2 + sum_j (W_lin s_j + W_quad s_j^2)
  W = diag(1/M_ii(q_first)) (dynamic.qp_weighting = inertia, default) or I (= paper Theorem 1).
  [ours, deviation from paper Theorem 1's ||tau - tau_des||^2] The UVMS spans inertias from ~25 kg
  (vehicle incl. added mass) to 6e-5 kg m^2 (wrist roll): with W = I the cheapest way to satisfy a CBF
  row is to move the low-inertia joints, which at 100 Hz zero-order hold produces accelerations of
  1e4 rad/s^2 (observed: divergence). Weighting by 1/M_ii penalises acceleration deviations instead;
  the rows, hence the safe set, are unchanged (any positive-definite weight keeps the guarantee).
  W is frozen at the first call so that P stays constant (derivation note D17).
  s.t. (a_j^T G z)/|a_j| + s_j >= l_j/|a_j|, s_j >= 0          (j in {velocity, energy})
  eps_y = 1e-6 regularises the 2-dimensional null space of B (8 thrusters, 6 DOF). The linear slack
  weight does NOT make the penalty exact on this model (derivation note D24: the rows' multipliers
  exceed it where W is large); dynamic.slack_policy = staged solves with the rows hard first and relaxes
  the velocity row, then both, only when no solution keeps them (SLACK_STAGES).
  CBF rows are normalised to unit tau-norm because OSQP's equilibration is computed once at setup.
  ONE persistent osqp.OSQP object, fixed sparsity (CBF rows dense), only q, Ax, l updated (u is
  constant and set once at setup), warm started. Two-pass accuracy (derivation note D17): a fast pass at
  eps_fast (1e-5) + polishing (polishing solves the reduced KKT system of the identified active set,
  so a successful polish is exact to ~1e-12); if polishing did not succeed, the status is not solved
  or a row check fails, the same problem is re-solved at eps_abs/eps_rel (1e-8) and checked again.
  After each solve every row is re-checked on tau (residual); ok=False and the fallback is used if
  the status is not solved or residual > tol.
Timing (TorqueResult): solve_time_s = QP only (OSQP update + solve, the optional tight re-solve and
  the row checks); step_time_s = the whole step (input checks, model.terms, rows, QP, checks).

Fallback (never raises in the loop): tau = h + J^T lambda_I (bias + gravity/buoyancy + contact
compensation on the nominal model, i.e. zero commanded acceleration), clipped to the actuator box
(joints clipped, vehicle wrench through ThrusterAllocation.allocate if available); if inputs are
non-finite (model cannot be evaluated): the previous accepted tau, or zero. Both flagged ok=False.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from uvms_scenario.reference import Reference
from uvms_scenario.scenario import QPWeighting, RowSet, Scenario, SlackPolicy
from uvms_scenario.schema import N_DOF, N_TASK
from uvms_scenario.task import Plane, task_errors

from . import prioritized_rows as prio
from .disturbance_observer import MomentumObserver
from .errors import L_matrix, SoftMinBarrier, barrier_scales, task_error_rates
from .finite import all_finite
from .linalg import solve
from .status import ControlStatus, DegradedMode
from .torque_qp import TorqueQP

N_VEHICLE = 6  # vehicle body DOFs at the front of zeta and tau
ROW_NAMES = ("velocity_cbf", "energy_cbf")
# Slack upper bounds [velocity, energy] of the solve stages (derivation note D24): both rows hard; the
# velocity row relaxed, the energy row (task error bounds, contact, force) hard; both relaxed. A stage runs
# only when the one before it has no solution, so slack appears only when the rows cannot all hold.
SLACK_STAGES = ((0.0, 0.0), (math.inf, 0.0), (math.inf, math.inf))
N_ROWS = len(ROW_NAMES)
# The mode a relaxed paper row puts the cycle in: its energy row carries every task bound, so its
# relaxation is reported as the most severe task group (force); derivation note D27.
PAPER_ROW_MODES = (DegradedMode.VELOCITY, DegradedMode.FORCE)


@dataclass
class TorqueResult:
    tau: np.ndarray
    status: ControlStatus  # the decision that produced tau (see uvms_cbf_control.status)
    qp_status: str  # solver detail for people (OSQP status or the fallback's reason)
    ok: bool  # tau is the QP's checked solution
    slack: np.ndarray  # (2,) [velocity, energy], in row units (unnormalised)
    iterations: int
    solve_time_s: float  # wall time of the QP only: OSQP update + solve (+ re-solve) + row checks
    active: list
    b_v: float
    b_d: float
    b_k: float
    xi: np.ndarray
    residual: float
    tau_des: np.ndarray = field(default_factory=lambda: np.zeros(N_DOF))
    thrust: np.ndarray | None = None
    row_margin: np.ndarray = field(default_factory=lambda: np.zeros(N_ROWS))  # a^T tau - l (>=0 satisfied)
    b_k_dot: float = 0.0
    e: np.ndarray = field(default_factory=lambda: np.zeros(N_TASK))
    step_time_s: float = 0.0  # wall time of the whole DynamicCBF.step (model terms, rows, QP, checks)
    resolved: bool = False  # True if the fast pass was not accepted and the QP was re-solved tight
    delta_hat: np.ndarray | None = None  # the observer's disturbance estimate (10,), derivation note D26
    relaxed_rows: tuple = ()  # row names that needed slack (derivation notes D24, D27)
    degraded: DegradedMode = DegradedMode.NONE  # row_set prioritized: how far the guarantee was left (D27)
    margin_capped: np.ndarray | None = None  # row_set prioritized: (10,) velocity rows with a capped margin


def _unsolved(tau, status, qp_status, iterations=0, slack=None, residual=math.inf, **values) -> TorqueResult:
    """A TorqueResult whose tau is not a checked QP solution (ok = False)."""
    values.setdefault("b_v", math.nan)
    values.setdefault("b_d", math.nan)
    values.setdefault("b_k", math.nan)
    values.setdefault("xi", np.full(N_DOF, np.nan))
    return TorqueResult(
        tau=tau,
        status=status,
        qp_status=qp_status,
        ok=False,
        slack=np.full(N_ROWS, np.nan) if slack is None else slack,
        iterations=iterations,
        solve_time_s=0.0,
        active=[],
        residual=residual,
        **values,
    )


class CommonRowTerms(NamedTuple):
    """The per-cycle quantities both row sets share (DynamicCBF.common_rows)."""

    h: np.ndarray  # c + d + g
    JtL: np.ndarray  # J^T lambda_I
    hJd: np.ndarray  # h + J^T lambda_I + delta_hat
    tau_des: np.ndarray
    xi: np.ndarray  # rho^-1 (zeta - zeta_r)
    e: np.ndarray  # task errors, paper eq. (8)
    b_k: float  # soft-min of all scaled barriers
    grad_e: np.ndarray
    x_dot_I: np.ndarray  # J zeta
    f_d_dot: float
    p_d_dot_t: np.ndarray
    R_d_IE: np.ndarray
    omega_d_I: np.ndarray


class DynamicCBF:
    """100 Hz torque layer. step(t, q, zeta, lambda_I, zeta_r, zeta_r_dot) -> TorqueResult; never raises."""

    def __init__(
        self,
        scenario: Scenario,
        model,
        plane: Plane,
        reference: Reference,
        delta_bar,
        dphi_bounds: tuple[float, float],
        thrusters=None,
        velocity_cbf=None,
        energy_cbf=None,
        actuator_limits=None,
        current=None,
    ):
        self.model = model
        self.plane = plane
        self.reference = reference
        self.M_lo, self.M_hi = scenario.M_lo, scenario.M_hi
        dy = scenario.dynamic
        self.vel_on = dy.velocity_cbf.enabled if velocity_cbf is None else bool(velocity_cbf)
        self.en_on = dy.energy_cbf.enabled if energy_cbf is None else bool(energy_cbf)
        act = dy.actuator_limits if actuator_limits is None else bool(actuator_limits)
        if act and thrusters is None:
            raise ValueError("actuator_limits requires a ThrusterAllocation (uvms_model.thrusters)")
        self.thr = thrusters
        self.K_v = np.array(dy.K_v, float)
        self.K_i = np.array(dy.K_i, float)
        self.sigma_max = float(dy.sigma_max)
        self.sigma = np.zeros(N_DOF)
        self.t_last = None
        self.rho = np.array(dy.rho, float)
        self.delta_bar = np.array(delta_bar, float)  # per-DOF bounds |delta_i| <= delta_bar_i
        ob = dy.disturbance_observer
        self.observer = MomentumObserver(ob.gain) if ob.enabled else None
        # the robust rows' bound: delta_bar, or with the estimate the bound of its error (derivation note D26)
        self.delta_bar_rows = self.delta_bar * (ob.margin if ob.enabled else 1.0)
        self.delta_hat = np.zeros(N_DOF)
        self.tau_cmd = np.zeros(N_DOF)  # the last command output (what acts until the next step)
        self.a_v = float(dy.velocity_cbf.alpha)
        self.a_d = float(dy.energy_cbf.alpha)
        self.gamma_d = float(dy.energy_cbf.gamma_d)
        self.eta = float(dy.energy_cbf.eta)
        self.scales = barrier_scales(self.M_lo, self.M_hi)
        self.soft_min = SoftMinBarrier(self.M_lo, self.M_hi, self.eta, self.scales)
        self.dphi_lo, self.dphi_hi = float(dphi_bounds[0]), float(dphi_bounds[1])
        self.tau_m_max = float(dy.joint_effort_max)
        self.res_tol = float(dy.residual_tol)
        self.current = current if (current is not None and dy.controller_knows_current) else None
        o = dy.osqp
        n_vehicle, n_arm = N_VEHICLE, N_DOF - N_VEHICLE
        if act:
            # z = [tau (10), y (2)], thrust f = B^+ tau_B + N_B y (N_B: null space of B, 8 thrusters, 6 DOF)
            B = np.asarray(thrusters.B, float)
            n_thr = B.shape[1]
            Bp = np.linalg.pinv(B)
            _, sv, Vt = np.linalg.svd(B)
            NB = Vt[np.sum(sv > 1e-9 * sv[0]) :].T  # (8, 8 - rank)
            ny = NB.shape[1]
            G = np.hstack([np.eye(N_DOF), np.zeros((N_DOF, ny))])
            C = np.zeros((n_thr + n_arm, N_DOF + ny))
            C[:n_thr, :n_vehicle] = Bp
            C[:n_thr, N_DOF:] = NB
            C[n_thr:, n_vehicle:N_DOF] = np.eye(n_arm)
            z_lo = np.concatenate([np.asarray(thrusters.f_min, float), -self.tau_m_max * np.ones(n_arm)])
            z_hi = np.concatenate([np.asarray(thrusters.f_max, float), self.tau_m_max * np.ones(n_arm)])
            reg = np.concatenate([np.zeros(N_DOF), 1e-6 * np.ones(ny)])
            self.n_thrusters = n_thr
        else:
            G, C, z_lo, z_hi, reg = np.eye(N_DOF), None, None, None, np.zeros(N_DOF)
            self.n_thrusters = 0
        self.act = act
        self.qp = None
        self.qp_args = (G, C, z_lo, z_hi, reg)
        self.qp_kw = dict(
            slack_lin=float(dy.slack_weight_linear),
            slack_quad=float(dy.slack_weight),
            eps_abs=o.eps_abs,
            eps_rel=o.eps_rel,
            max_iter=o.max_iter,
            polishing=o.polishing,
            eps_fast=o.eps_fast,
            check_termination=o.check_termination,
        )
        self.weighting = dy.qp_weighting
        self.slack_policy = dy.slack_policy
        self.z_lo, self.z_hi = z_lo, z_hi
        self.tau_prev = np.zeros(N_DOF)
        self.row_set = dy.row_set
        if self.row_set is RowSet.PRIORITIZED:  # derivation note D27
            self.row_names = prio.ROW_NAMES
            self.rows_on = (bool(self.en_on),) * prio.N_ENERGY + (bool(self.vel_on),) * (
                prio.N_ROWS - prio.N_ENERGY
            )
            w = dy.slack_priority_weights
            self.qp_kw["slack_lin"] = prio.slack_weights(
                {
                    DegradedMode.VELOCITY: w[0],
                    DegradedMode.FORCE: w[1],
                    DegradedMode.POSITION: w[2],
                    DegradedMode.ORIENTATION: w[3],
                }
            )
            self.dt = 1.0 / float(scenario.rates.controller_hz)
            self.gamma_v = min(1.0, self.a_v * self.dt)  # discrete-time CBF rate of the velocity rows
            self.margin_cap = float(dy.velocity_cbf.margin_cap)
            self.group_barriers = prio.GroupBarriers(self.M_lo, self.M_hi, self.eta, self.scales)
            self.eye = np.eye(N_DOF)
        else:
            self.row_names = ROW_NAMES
            self.rows_on = (bool(self.vel_on), bool(self.en_on))
        self.n_rows = len(self.row_names)
        self.rows_on_arr = np.array(self.rows_on)
        self.all_rows_on = all(self.rows_on)
        self.W_inv = None  # 1 / W of the QP objective, set with the QP at the first cycle

    def reset(self):
        if self.observer is not None:
            self.observer.reset()
        self.delta_hat = np.zeros(N_DOF)
        self.tau_cmd = np.zeros(N_DOF)
        self.sigma = np.zeros(N_DOF)
        self.t_last = None
        self.tau_prev = np.zeros(N_DOF)

    # ------------------------------------------------------------ row construction (pure, testable)
    def rows(self, t, zeta, lambda_I, zeta_r, zeta_r_dot, terms):
        """Return dict with tau_des, a (n_rows, 10) raw tau-coefficients, l (n_rows,) raw lower bounds and
        the barrier values, for the scenario's row set. Row j is satisfied iff a[j] @ tau >= l[j]."""
        if self.row_set is RowSet.PRIORITIZED:
            return self.prioritized_rows(t, zeta, lambda_I, zeta_r, zeta_r_dot, terms)
        return self.paper_rows(t, zeta, lambda_I, zeta_r, zeta_r_dot, terms)

    def common_rows(self, t, zeta, lambda_I, zeta_r, zeta_r_dot, terms) -> CommonRowTerms:
        """What both row sets build on: tau_des, xi, the task errors and their soft-min barrier."""
        M, J = terms.M, terms.J
        h = terms.c + terms.d + terms.g
        JtL = lambda_I @ J  # J^T lambda_I
        hJ = h + JtL  # h + J^T lambda_I, in tau_des and in the velocity rows
        hJd = hJ + self.delta_hat  # + the disturbance estimate (zero without the observer, D26)
        dz = zeta - zeta_r
        tau_des = M @ (zeta_r_dot - self.K_v * dz - self.K_i * self.sigma) + hJd  # derivation note D14
        f = float(self.plane.n_s_I @ lambda_I[:3])
        f_d, f_d_dot, p_d_t, p_d_dot_t, R_d_IE, omega_d_I = self.reference.at(t)
        e = task_errors(f, terms.p_e_I, terms.R_IE, f_d, p_d_t, R_d_IE, self.plane)  # paper eq. (8)
        b_k, grad_e = self.soft_min(e)  # paper eq. (28), derivation note D10
        x_dot_I = J @ zeta
        return CommonRowTerms(
            h,
            JtL,
            hJd,
            tau_des,
            dz / self.rho,
            e,
            b_k,
            grad_e,
            x_dot_I,
            f_d_dot,
            p_d_dot_t,
            R_d_IE,
            omega_d_I,
        )

    def error_rates(self, c: CommonRowTerms, terms, grad_force) -> np.ndarray:
        """e_dot with the worst-case Phi' for a barrier whose force gradient is grad_force (D11)."""
        vn = float(self.plane.n_s_I @ c.x_dot_I[:3])
        dphi_w = self.dphi_lo if grad_force * vn > 0.0 else self.dphi_hi
        L = L_matrix(terms.R_IE, c.R_d_IE)  # derivation note D4
        return task_error_rates(
            c.x_dot_I[:3],
            c.x_dot_I[3:],
            terms.R_IE,
            c.R_d_IE,
            self.plane,
            dphi_w,
            c.f_d_dot,
            c.p_d_dot_t,
            c.omega_d_I,
            L,
        )  # paper eq. (9), derivation note D4

    def energy_row_common(self, zeta, lambda_I, terms, c: CommonRowTerms) -> float:
        """The part of the prioritized energy rows' bound that is not the barrier's (paper eq. (32a), D9)."""
        return (
            -zeta @ terms.d
            - terms.g @ zeta
            - lambda_I @ c.x_dot_I
            - zeta @ self.delta_hat
            + self.delta_bar_rows @ np.abs(zeta)
        )

    def paper_rows(self, t, zeta, lambda_I, zeta_r, zeta_r_dot, terms):
        """The paper's two rows [velocity, energy] (paper Theorem 1)."""
        c = self.common_rows(t, zeta, lambda_I, zeta_r, zeta_r_dot, terms)
        M, xi = terms.M, c.xi
        # velocity CBF  # paper eqs. (24), (32b) (+ zeta_r_dot, derivation note D7)
        b_v = 0.5 * (1.0 - xi @ xi)
        xr = xi / self.rho
        w = solve(M, xr)
        l_v = -self.a_v * b_v - w @ c.hJd + self.delta_bar_rows @ np.abs(w) - xr @ zeta_r_dot
        # energy CBF  # paper eqs. (30), (32a) (+ contact, dissipation, derivation note D9)
        e_dot = self.error_rates(c, terms, c.grad_e[0])
        b_k_dot = float(c.grad_e @ e_dot)
        KE = 0.5 * zeta @ M @ zeta
        b_d = -KE + self.gamma_d * c.b_k
        a = np.empty((N_ROWS, N_DOF))  # rows [a_v; a_d] = [-w; -zeta]
        np.negative(w, out=a[0])
        np.negative(zeta, out=a[1])
        l_d = (  # the terms of energy_row_common, summed in this order (the paper rows' numbers, bit for bit)
            -self.a_d * b_d
            - zeta @ terms.d
            - terms.g @ zeta
            - lambda_I @ c.x_dot_I
            - zeta @ self.delta_hat
            + self.delta_bar_rows @ np.abs(zeta)
            - self.gamma_d * b_k_dot
        )
        return dict(
            tau_des=c.tau_des,
            a=a,
            l=np.array([l_v, l_d]),
            xi=xi,
            b_v=b_v,
            b_d=b_d,
            b_k=c.b_k,
            b_k_dot=b_k_dot,
            e=c.e,
            h=c.h,
            JtL=c.JtL,
        )

    def prioritized_rows(self, t, zeta, lambda_I, zeta_r, zeta_r_dot, terms):
        """Energy rows per task group, then the sampled-data velocity rows (derivation note D27)."""
        c = self.common_rows(t, zeta, lambda_I, zeta_r, zeta_r_dot, terms)
        M, xi = terms.M, c.xi
        b_v = 0.5 * (1.0 - xi @ xi)  # paper eq. (24), reported
        b_g, grad_g = self.group_barriers.stacked(c.e)
        e_dot = self.error_rates(c, terms, grad_g[0, 0])  # worst-case Phi' of the force group, D11
        KE = 0.5 * zeta @ M @ zeta
        # energy rows: paper eqs. (30), (32a) per group (the same a = -zeta; derivation note D27)
        common_l = self.energy_row_common(zeta, lambda_I, terms, c)
        l_energy = -self.a_d * (-KE + self.gamma_d * b_g) + common_l - self.gamma_d * (grad_g @ e_dot)
        vel = prio.sampled_velocity_rows(
            solve(M, self.eye),  # M^-1, once per step: every velocity row is a row of it
            c.hJd,
            zeta,
            zeta_r,
            zeta_r_dot,
            self.rho,
            self.dt,
            self.delta_bar_rows,
            self.gamma_v,
            self.margin_cap,
        )
        a = np.empty((prio.N_ROWS, N_DOF))
        np.negative(zeta, out=a[0])
        a[1 : prio.N_ENERGY] = a[0]
        a[prio.N_ENERGY :] = vel.a
        b_d = -KE + self.gamma_d * c.b_k
        return dict(
            tau_des=c.tau_des,
            a=a,
            l=np.concatenate([l_energy, vel.l]),
            xi=xi,
            b_v=b_v,
            b_d=b_d,
            b_k=c.b_k,
            b_k_dot=float(c.grad_e @ e_dot),
            e=c.e,
            h=c.h,
            JtL=c.JtL,
            margin_capped=vel.margin_capped,
        )

    def terms(self, t, q, zeta):
        vc = self.current(t) if self.current is not None else None  # None: zero current (zeta_rel = zeta)
        return self.model.terms(q, zeta, vc)

    def fallback_tau(self, h, JtL):
        """tau = h + J^T lambda (zero commanded acceleration on the nominal model), in the actuator box."""
        tau = h + JtL
        tau[N_VEHICLE:] = np.clip(tau[N_VEHICLE:], -self.tau_m_max, self.tau_m_max)
        if self.act and self.thr is not None:
            try:
                _, wrench_B, _ = self.thr.allocate(tau[:N_VEHICLE])
                tau[:N_VEHICLE] = wrench_B
            except Exception:  # noqa: BLE001 - fallback must not raise
                pass
        return tau

    def hold(self, status: ControlStatus, qp_status: str) -> TorqueResult:
        """The previous accepted tau (or zero), flagged: inputs unusable, the model is not evaluated."""
        return _unsolved(self.tau_prev.copy(), status, qp_status)

    def step(self, t, q, zeta, lambda_I, zeta_r, zeta_r_dot) -> TorqueResult:
        t0 = time.perf_counter()
        q = np.asarray(q, float)
        zeta = np.asarray(zeta, float)
        lambda_I = np.asarray(lambda_I, float)
        zeta_r = np.asarray(zeta_r, float)
        zeta_r_dot = np.asarray(zeta_r_dot, float)
        finite = (
            q.shape == (N_DOF + 1,)
            and zeta.shape == (N_DOF,)
            and lambda_I.shape == (6,)
            and math.isfinite(t)
            and all_finite(q, zeta, lambda_I, zeta_r, zeta_r_dot)
        )
        if not finite:
            res = self.hold(ControlStatus.NONFINITE_INPUT, "rejected:nonfinite_input")
            res.step_time_s = time.perf_counter() - t0
            self.tau_cmd = res.tau
            return res
        # integral of the velocity error (rectangle rule over the controller period)
        if self.t_last is not None and t > self.t_last:
            sigma = self.sigma + (t - self.t_last) * (zeta - zeta_r)
            self.sigma = np.minimum(np.maximum(sigma, -self.sigma_max), self.sigma_max)  # = np.clip, cheaper
        self.t_last = t
        try:
            terms = self.terms(t, q, zeta)
            if self.observer is not None:  # derivation note D26
                hJ_now = terms.c + terms.d + terms.g + terms.J.T @ lambda_I
                self.delta_hat = self.observer.update(t, terms.M, zeta, self.tau_cmd, hJ_now).copy()
            R = self.rows(t, zeta, lambda_I, zeta_r, zeta_r_dot, terms)
        except Exception as ex:  # noqa: BLE001 - never raise in the loop
            res = self.hold(ControlStatus.MODEL_ERROR, f"fallback:model_error:{type(ex).__name__}")
            res.step_time_s = time.perf_counter() - t0
            self.tau_cmd = res.tau
            return res
        if self.qp is None:  # built once; the weights are frozen at the first configuration
            W = 1.0 / np.diag(terms.M) if self.weighting is QPWeighting.INERTIA else np.ones(N_DOF)
            self.W_inv = 1.0 / W
            z_scale = None
            if self.row_set is RowSet.PRIORITIZED:  # solve in u = W^1/2 tau (derivation note D27)
                z_scale = np.ones(self.qp_args[0].shape[1])
                z_scale[:N_DOF] = np.sqrt(self.W_inv)
            self.qp = TorqueQP(*self.qp_args, W_diag=W, n_rows=self.n_rows, z_scale=z_scale, **self.qp_kw)
        t1 = time.perf_counter()
        res = self.solve_rows(R)
        t2 = time.perf_counter()
        res.delta_hat = self.delta_hat
        self.tau_cmd = res.tau
        res.solve_time_s = t2 - t1
        res.step_time_s = t2 - t0
        return res

    def check(self, x, an, ln_true, on, s_floor=None, slack_upper=None):
        """Re-check every row on the returned tau (derivation note D17). None if x is unusable, else
        (residual, z, s, tau, normalised margins, C_box z or None, number of box rows within 1e-7 of a
        bound). s_floor: slack of rows the solver did not see (no tau-coefficients, D27). slack_upper:
        the slacks' upper bounds of this solve (0: a hard row, D24)."""
        if x is None or not math.isfinite(float(x.sum())):
            return None
        nz = self.qp.nz
        z, s = x[:nz], np.maximum(x[nz:], 0.0)
        if slack_upper is not None:  # the slack box is exact: OSQP's tolerance residue is not slack (D24)
            s = np.minimum(s, slack_upper)
        if s_floor is not None:
            s = np.maximum(s, s_floor)
        tau = z[:N_DOF].copy() if self.qp.g_is_identity else self.qp.G @ z  # G is (N_DOF, nz)
        margin_n = an @ tau - ln_true  # normalised rows (-inf if off -> +inf margin)
        residual = 0.0
        for j, (m_j, s_j) in enumerate(zip(margin_n.tolist(), s.tolist())):
            if on[j]:
                residual = max(residual, -(m_j + s_j))
        cz, n_at_box = None, 0
        if self.qp.has_box:
            cz = self.qp.C_box @ z
            gap = np.minimum(cz - self.z_lo, self.z_hi - cz)  # distance to the nearer bound (< 0: violated)
            residual = max(residual, -float(gap.min()))
            n_at_box = int(np.count_nonzero(gap < 1e-7))
        return float(residual), z, s, tau, margin_n, cz, n_at_box

    def normalised_rows(self, tau_des, a, l):
        """Rows scaled to unit tau-norm: (norms, a_hat, l_hat of the rows that are on, l_hat for the
        solver with far-away rows dropped)."""
        on = self.rows_on
        # per-row scalar arithmetic (2 rows): numpy calls on 2-element arrays cost more than the maths
        na = [1.0] * N_ROWS
        an = np.zeros(a.shape)
        ln_true = [-math.inf] * N_ROWS
        ln = [-math.inf] * N_ROWS
        # A row whose bound lies far below anything tau can reach is dropped from THIS solve (l = -inf):
        # huge finite bounds wreck OSQP's relative tolerance. It is still checked on the solution below
        # (if tau violated it the residual check fails -> fallback), so nothing is lost.
        far = -(1e3 + 10.0 * math.sqrt(float(tau_des @ tau_des)))
        for j, l_j in enumerate(l.tolist()):
            nr = math.sqrt(float(a[j] @ a[j]))
            if nr >= 1e-9:  # else e.g. energy row at zeta = 0 (derivation note D12): 0 >= l
                na[j] = nr
                an[j] = a[j] / nr
            if on[j]:
                ln_true[j] = l_j / na[j]
                ln[j] = -math.inf if ln_true[j] < far else ln_true[j]
        return na, an, ln_true, ln

    def normalised_rows_metric(self, tau_des, a, l):
        """As normalised_rows, in the QP's metric: each row scaled to unit norm in u = W^1/2 tau, so a
        row's multiplier is twice its violation whatever the inertia spread (derivation note D27)."""
        na = np.sqrt((a * a) @ self.W_inv)
        small = na < 1e-9  # e.g. the energy rows at zeta = 0 (derivation note D12): 0 >= l
        na[small] = 1.0
        an = a / na[:, None]
        an[small] = 0.0
        ln_true = np.where(self.rows_on_arr, l / na, -np.inf)
        far = -(1e3 + 10.0 * math.sqrt(float((tau_des * tau_des) @ (1.0 / self.W_inv))))
        # a row without tau-coefficients is not the solver's business: its slack is max(0, l) (D12, D27)
        ln = np.where((ln_true < far) | small, -np.inf, ln_true)
        s_floor = np.where(small & self.rows_on_arr, np.maximum(ln_true, 0.0), 0.0)
        return na.tolist(), an, ln_true.tolist(), ln, s_floor

    def solve_rows(self, R):
        tau_des, a, l = R["tau_des"], R["a"], R["l"]
        on = self.rows_on
        s_floor = None
        if self.row_set is RowSet.PRIORITIZED:
            na, an, ln_true, ln, s_floor = self.normalised_rows_metric(tau_des, a, l)
        else:
            na, an, ln_true, ln = self.normalised_rows(tau_des, a, l)
        common = dict(
            b_v=float(R["b_v"]),
            b_d=float(R["b_d"]),
            b_k=float(R["b_k"]),
            xi=R["xi"],
            tau_des=tau_des,
            b_k_dot=R["b_k_dot"],
            e=R["e"],
        )
        if not (math.isfinite(float(an.sum() + tau_des.sum())) and not any(map(math.isnan, ln_true))):
            return _unsolved(
                self.fallback_tau(R["h"], R["JtL"]),
                ControlStatus.QP_FAILED,
                "fallback:nonfinite_rows",
                slack=np.full(self.n_rows, np.nan),
                **common,
            )
        ln_true = np.array(ln_true)
        if self.row_set is RowSet.PRIORITIZED:
            stages = (None,)  # one solve: the priority weights order the relaxation (derivation note D27)
        elif self.slack_policy is SlackPolicy.PENALTY:
            stages = (SLACK_STAGES[2],)
        else:
            stages = SLACK_STAGES if on[0] and on[1] else (SLACK_STAGES[0], SLACK_STAGES[2])
        status, it, x, chk, resolved, stage = "not_run", 0, None, None, False, 0
        try:
            for stage, slack_upper in enumerate(stages):
                last = stage == len(stages) - 1
                sol = self.qp.solve(tau_des, an, ln, slack_upper)
                it += int(sol.info.iter)
                resolved = False
                if str(sol.info.status) != "solved" and not last:
                    continue  # no solution with these rows hard: relax the next row (derivation note D24)
                if not self.qp.fast_pass_accepted(sol):
                    sol, resolved = self.qp.resolve_tight(), True
                    it += int(sol.info.iter)
                status, x = str(sol.info.status), sol.x
                chk = self.check(x, an, ln_true, on, s_floor, slack_upper) if status == "solved" else None
                if chk is not None and chk[0] > self.res_tol and not resolved:
                    sol, resolved = self.qp.resolve_tight(), True  # row check failed: tight re-solve
                    status, x = str(sol.info.status), sol.x
                    it += int(sol.info.iter)
                    chk = self.check(x, an, ln_true, on, s_floor, slack_upper) if status == "solved" else None
                if chk is not None or last:
                    break
        except Exception as ex:  # noqa: BLE001
            status, x, chk, resolved = f"osqp_exception:{type(ex).__name__}", None, None, False
        if chk is None:
            return _unsolved(
                self.fallback_tau(R["h"], R["JtL"]),
                ControlStatus.QP_FAILED,
                f"fallback:{status}",
                iterations=it,
                resolved=resolved,
                slack=np.full(self.n_rows, np.nan),
                **common,
            )
        residual, z, s, tau, margin_n, cz, nb = chk
        # one pass over the rows: physical slack, active rows (at their bound), relaxed rows (slack > 1e-7)
        names = self.row_names
        slack_list, active, relaxed_rows = [], [], []
        for name, s_j, m_j, na_j, on_j in zip(names, s.tolist(), margin_n.tolist(), na, on):
            if on_j:
                s_phys = s_j * na_j
                slack_list.append(s_phys)
                if m_j + s_j < 1e-7:
                    active.append(name)
                if s_phys > 1e-7:
                    relaxed_rows.append(name)
            else:
                slack_list.append(0.0)
        slack_phys = np.array(slack_list)
        if nb:
            active.append(f"actuator_box:{nb}")
        row_margin = a @ tau - l
        if not self.all_rows_on:
            row_margin = np.where(self.rows_on_arr, row_margin, np.inf)
        if residual > self.res_tol:
            res = _unsolved(
                self.fallback_tau(R["h"], R["JtL"]),
                ControlStatus.QP_FAILED,
                f"fallback:residual {residual:.2e}",
                iterations=it,
                slack=slack_phys,
                residual=residual,
                row_margin=row_margin,
                resolved=resolved,
                **common,
            )
            res.active = active
            return res
        self.tau_prev = tau.copy()
        thrust = cz[: self.n_thrusters] if self.act else None
        relaxed_rows = tuple(relaxed_rows)
        relaxed = bool(relaxed_rows)
        capped = R.get("margin_capped")
        relaxed_mask = [v > 1e-7 for v in slack_list]
        degraded = (
            prio.degraded_mode(np.array(relaxed_mask), bool(capped.any()))
            if self.row_set is RowSet.PRIORITIZED
            else max((m for m, r in zip(PAPER_ROW_MODES, relaxed_mask) if r), default=DegradedMode.NONE)
        )
        return TorqueResult(
            tau=tau,
            status=ControlStatus.QP_RELAXED if relaxed else ControlStatus.OK,
            qp_status="solved_with_slack" if relaxed else "solved",
            relaxed_rows=relaxed_rows,
            degraded=degraded,
            margin_capped=capped,
            ok=True,
            slack=slack_phys,
            iterations=it,
            solve_time_s=0.0,
            active=active,
            residual=residual,
            thrust=thrust,
            row_margin=row_margin,
            resolved=resolved,
            **common,
        )
