"""Dynamic safety layer: torque QP with velocity and energy CBF rows (paper Theorem 1), pure numpy + OSQP.

Dynamics (paper eq. (7)):  M zeta_dot + c + d + g + J^T lambda_I + delta = tau,  h := c + d + g.

Rows (dynamic.row_set, derivation note D27): paper_rows.PaperRows (the paper's velocity and energy
rows, paper eqs. (24), (30), (32a), (32b)) or prioritized_rows.PrioritizedRows (energy rows per task
group and sampled-data velocity rows per DOF), both on the shared prologue of row_common (tau_des, the
task errors, the barriers). DynamicCBF picks the row set once and runs its rows through the QP below.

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
  s.t. (a_j^T G z)/|a_j| + s_j >= l_j/|a_j|, s_j >= 0          (j: the row set's rows)
  eps_y = 1e-6 regularises the 2-dimensional null space of B (8 thrusters, 6 DOF). The linear slack
  weight does NOT make the penalty exact on this model (derivation note D24: the rows' multipliers
  exceed it where W is large); dynamic.slack_policy = staged solves with the rows hard first and relaxes
  the velocity row, then both, only when no solution keeps them (paper_rows.SLACK_STAGES; the
  prioritized rows: one solve, their slack weights order the relaxation, D27).
  CBF rows are normalised (the row set's normalisation: unit tau-norm for the paper's rows, unit norm in
  u = W^1/2 tau for the prioritized ones) because OSQP's equilibration is computed once at setup.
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
from uvms_scenario.scenario import QPWeighting, RowSet, Scenario
from uvms_scenario.schema import N_DOF, N_TASK
from uvms_scenario.task import Plane

from .actuation_delay import NS, ActuationTimeline, predict_state
from .certificate import EVIDENCE, status_flags, torque_certificate
from .disturbance_observer import MomentumObserver
from .finite import all_finite
from .force_estimate import ForceEstimate, ForceEstimator, ForceEvidence
from .linalg import solve
from .paper_rows import N_ROWS, PaperRows
from .period_disturbance import DisturbanceTracker
from .prioritized_rows import PrioritizedRows
from .robust_rows import RobustCycle, RobustRows
from .row_common import NormalisedRows, RowPrologue, Rows, RowSetStrategy
from .status import SLACK_TOLERANCE, ControlStatus, DegradedMode, Uncertified
from .torque_qp import TorqueQP

N_VEHICLE = 6  # vehicle body DOFs at the front of zeta and tau
# The strategy of each row set (derivation note D27), built once from the scenario and the RowPrologue.
ROW_SETS = {RowSet.PAPER: PaperRows, RowSet.PRIORITIZED: PrioritizedRows, RowSet.ROBUST: RobustRows}


def shift_periods(n: float) -> float:
    """The multiple of the per-period change the claim takes for a shift of n periods (D32)."""
    return max(n, math.sqrt(n))


def mean_shift_periods(n0: float, n1: float) -> float:
    """The mean of shift_periods over shifts n0..n1 (periods, 0 <= n0 <= n1): the multiple the claim takes
    for an interval whose instants lie n0..n1 periods after the measured one (D32); shift_periods(n0) when
    the interval is a point."""
    n0 = max(0.0, n0)
    n1 = max(n0, n1)
    if n1 - n0 <= 1e-12:
        return shift_periods(n0)

    def integral(n):  # of max(n, sqrt n) from 0: sqrt below one period, linear beyond
        return 2.0 / 3.0 * n**1.5 if n <= 1.0 else 2.0 / 3.0 + 0.5 * (n * n - 1.0)

    return (integral(n1) - integral(n0)) / (n1 - n0)


class DelayCycle(NamedTuple):
    """The free-running graph's timing of one cycle (DynamicCBF.delay_cycle, derivation note D32)."""

    lead_lo: float  # s from the state's time to this command's application: at least
    lead_hi: float  # ... at most (the state's age + the measured delay's bound)
    d_mid: float  # s from the tick to the application the prediction takes for the commands sent
    hold: float  # s the command may act (the period + the delay's spread)
    exceeded: bool  # beyond the design's max_delay, or a missed deadline: DELAYED
    late: bool  # a missed deadline
    late_before: bool  # an earlier cycle's command started later than it assumed (reported since)
    state_age: float  # s


@dataclass
class TorqueResult:
    tau: np.ndarray
    status: ControlStatus  # the decision that produced tau (see uvms_cbf_control.status)
    qp_status: str  # solver detail for people (OSQP status or the fallback's reason)
    ok: bool  # tau is the QP's checked solution
    slack: np.ndarray  # (n_rows,) in row order of the row set's names, in row units (unnormalised)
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
    degraded: DegradedMode = DegradedMode.NONE  # how far the guarantee was left (D27)
    margin_capped: np.ndarray | None = None  # row_set prioritized: (10,) velocity rows with a capped margin
    uncertified: Uncertified = Uncertified(0)  # the cycle's certificate (derivation note D28)
    force_estimate: float = math.nan  # N: the normal force the rows used (robust: D29's estimate)
    force_bound: float = math.nan  # N: its stated error bound (robust), NaN otherwise
    disturbance_bound: np.ndarray | None = None  # robust: (10,) the box hull of the claimed error set (D30)
    delay: DelayCycle | None = None  # the free-running graph's timing of the cycle (robust, D32)

    @property
    def certified(self) -> bool:
        return not self.uncertified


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


def _reported(R: Rows) -> dict:
    """The TorqueResult fields of the rows' values, whatever the solve's outcome."""
    return dict(
        b_v=float(R.b_v),
        b_d=float(R.b_d),
        b_k=float(R.b_k),
        xi=R.xi,
        tau_des=R.tau_des,
        b_k_dot=R.b_k_dot,
        e=R.e,
    )


class RowCheck(NamedTuple):
    """The rows re-checked on a solution x (DynamicCBF.check, derivation note D17)."""

    residual: float  # the largest violation of a row (beyond its slack) or of the actuator box
    z: np.ndarray
    s: np.ndarray  # the slacks (normalised row units)
    tau: np.ndarray
    margin_n: np.ndarray  # normalised margins an tau - ln_true
    cz: np.ndarray | None  # C_box z (None without actuator limits)
    n_at_box: int  # box rows within 1e-7 of a bound


class StagedSolution(NamedTuple):
    """What the solve stages returned (DynamicCBF.solve_stages): the checked solution, or check None."""

    status: str  # the solver's status of the last solve (or the exception)
    iterations: int  # over every solve of the cycle
    resolved: bool  # the last solve was a tight re-solve
    check: RowCheck | None  # None: no solved stage (the fallback is used)


def qp_variables(thrusters, tau_m_max: float):
    """The QP's variable with actuator limits (derivation note D13): z = [tau (10), y (2)], thrust
    f = B^+ tau_B + N_B y (N_B: null space of B, 8 thrusters, 6 DOF). Returns (G, C_box, z_lo, z_hi,
    reg_diag): tau = G z, z_lo <= C_box z = [f; tau_m] <= z_hi, eps_y = 1e-6 on y."""
    n_vehicle, n_arm = N_VEHICLE, N_DOF - N_VEHICLE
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
    z_lo = np.concatenate([np.asarray(thrusters.f_min, float), -tau_m_max * np.ones(n_arm)])
    z_hi = np.concatenate([np.asarray(thrusters.f_max, float), tau_m_max * np.ones(n_arm)])
    reg = np.concatenate([np.zeros(N_DOF), 1e-6 * np.ones(ny)])
    return G, C, z_lo, z_hi, reg


def unconstrained_qp_variables():
    """The QP's variable without actuator limits: z = tau, G = I, no box (qp_variables' tuple)."""
    return np.eye(N_DOF), None, None, None, np.zeros(N_DOF)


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
        robust=None,
        asynchronous: bool = False,
    ):
        self.model = model
        self.plane = plane
        dy = scenario.dynamic
        self.vel_on = dy.velocity_cbf.enabled if velocity_cbf is None else bool(velocity_cbf)
        self.en_on = dy.energy_cbf.enabled if energy_cbf is None else bool(energy_cbf)
        act = dy.actuator_limits if actuator_limits is None else bool(actuator_limits)
        if act and thrusters is None:
            raise ValueError("actuator_limits requires a ThrusterAllocation (uvms_model.thrusters)")
        self.thr = thrusters
        self.sigma_max = float(dy.sigma_max)
        self.sigma = np.zeros(N_DOF)
        self.t_last = None
        ob = dy.disturbance_observer
        self.observer = MomentumObserver(ob.gain) if ob.enabled else None
        self.delta_hat = np.zeros(N_DOF)
        self.tau_cmd = np.zeros(N_DOF)  # the last command output (what acts until the next step)
        self.prologue = RowPrologue.of(scenario, plane, reference, delta_bar, dphi_bounds)
        self.eta = self.prologue.soft_min.eta
        self.row_set = scenario.row_set  # dynamic.row_set, or the controller profile's (auto)
        if self.row_set is RowSet.ROBUST and robust is None:
            raise ValueError("row_set robust needs its design (uvms_cbf_control.robust_design)")
        extra = {"first_bound": robust.first_period_bound} if self.row_set is RowSet.ROBUST else {}
        self.row_strategy: RowSetStrategy = ROW_SETS[self.row_set].of(
            scenario, self.prologue, self.vel_on, self.en_on, **extra
        )  # derivation notes D27, D31
        self.tau_m_max = float(dy.joint_effort_max)
        self.res_tol = float(dy.residual_tol)
        self.current = current if (current is not None and dy.controller_knows_current) else None
        o = dy.osqp
        G, C, z_lo, z_hi, reg = (
            qp_variables(thrusters, self.tau_m_max) if act else unconstrained_qp_variables()
        )
        self.n_thrusters = np.shape(thrusters.B)[1] if act else 0
        self.act = act
        self.qp = None
        self.qp_args = (G, C, z_lo, z_hi, reg)
        self.qp_kw = dict(
            slack_lin=self.row_strategy.slack_lin,
            slack_quad=float(dy.slack_weight),
            eps_abs=o.eps_abs,
            eps_rel=o.eps_rel,
            max_iter=o.max_iter,
            polishing=o.polishing,
            eps_fast=o.eps_fast,
            check_termination=o.check_termination,
        )
        self.weighting = dy.qp_weighting
        self.z_lo, self.z_hi = z_lo, z_hi
        self.tau_prev = np.zeros(N_DOF)
        self.W_inv = None  # 1 / W of the QP objective, set with the QP at the first cycle
        self.robust = self.row_set is RowSet.ROBUST
        ablate = dy.robust  # the robust rows' ablation switches (one per part of D29-D31)
        self.force_estimator = (  # derivation note D29
            ForceEstimator(robust.force) if self.robust and ablate.force_estimate else None
        )
        self.raw_force = robust.force if self.robust and not ablate.force_estimate else None
        self.tracker = (  # derivation note D30
            DisturbanceTracker(robust.disturbance, ablate.measured_disturbance) if self.robust else None
        )
        self.M_prev = None
        self.force = None  # robust: this cycle's ForceEstimate
        self.held = None  # robust: whether the last cycle's disturbance claim held (D30)
        # the free-running graph (robust): when the commands act, from the plant's reports (D32); None: the
        # synchronous loop (headless, lockstep), where a command acts from its state's time for one period
        self.dt = 1.0 / float(scenario.rates.controller_hz)
        # dynamic.robust.delay_compensation false (the ablation): computed as if synchronous
        compensate = self.robust and asynchronous and ablate.delay_compensation
        self.timeline = ActuationTimeline(N_DOF, robust.max_delay) if compensate else None
        self.max_delay = robust.max_delay if self.robust else math.inf
        self.state_ns = None  # the last cycle's state time (int ns; the free-running graph)
        self.delay = None  # the last cycle's DelayCycle (the free-running graph)

    @property
    def row_names(self) -> tuple[str, ...]:
        return self.row_strategy.layout.names

    @property
    def rows_on(self) -> tuple[bool, ...]:
        return self.row_strategy.layout.on

    @property
    def n_rows(self) -> int:
        return len(self.row_strategy.layout.names)

    def reset(self):
        if self.observer is not None:
            self.observer.reset()
        self.delta_hat = np.zeros(N_DOF)
        self.tau_cmd = np.zeros(N_DOF)
        self.sigma = np.zeros(N_DOF)
        self.t_last = None
        self.tau_prev = np.zeros(N_DOF)
        if self.force_estimator is not None:
            self.force_estimator.reset()
        if self.tracker is not None:
            self.tracker.reset()
        self.M_prev = None
        if self.timeline is not None:
            self.timeline.reset()
        self.state_ns = None

    # ------------------------------------------------------------ row construction (pure, testable)
    def rows(self, t, zeta, lambda_I, zeta_r, zeta_r_dot, terms, cycle=None, soft_min=None) -> Rows:
        """The scenario's row set on this cycle: tau_des, a (n_rows, 10) raw tau-coefficients, l (n_rows,)
        raw lower bounds and the barrier values. Row j is satisfied iff a[j] @ tau >= l[j]. cycle,
        soft_min: the robust rows' RobustCycle and tightened barrier (robust_inputs)."""
        c = self.prologue.common_rows(
            t, zeta, lambda_I, zeta_r, zeta_r_dot, terms, self.sigma, self.delta_hat, soft_min
        )
        return self.row_strategy.rows(c, zeta, lambda_I, zeta_r, zeta_r_dot, terms, cycle)

    def robust_inputs(self, t, zeta, lambda_I, terms, dt_step, applied=None):
        """The robust rows' inputs of this cycle: lambda_I along the normal at the force estimate (D29),
        the disturbance claim for the next period with the last one checked (D30), M_dot, and the soft-min
        barrier with the force bounds tightened by the estimate's bound. Returns (lambda_I, RobustCycle,
        soft_min); the estimate and the check are kept for the certificate."""
        n = self.plane.n_s_I
        f_measured = float(n @ lambda_I[:3])
        chi = float(n @ (terms.p_e_I - self.plane.p_s_I))
        v_n = float(n @ (terms.J[:3] @ zeta))
        if self.force_estimator is not None:
            est = self.force_estimator.update(f_measured, chi, v_n, dt_step)
        else:  # the ablation: the raw measurement, untightened; its noise's change bounds the claim's force
            n_bar = self.raw_force.n_sigma * self.raw_force.noise_std
            est = ForceEstimate(f_measured, 0.0, ForceEvidence.CONSISTENT, f_measured, n_bar, 2.0 * n_bar)
        self.force = est
        # lambda_I of tau_des and the rows: the filter's estimate, whose error changes smoothly from one
        # period to the next (the disturbance claim bounds that change); the barrier takes the tighter f_hat
        lam = np.zeros(6)
        lam[:3] = n * est.f_filtered
        J_t_n = terms.J[:3].T @ n  # J^T [n; 0]: the direction of a normal-force error in tau
        hJ = terms.c + terms.d + terms.g + J_t_n * est.f_filtered
        tau_applied, half = (self.tau_cmd, None) if applied is None else applied
        claim, self.held = self.tracker.update(
            t, terms.M, zeta, tau_applied, hJ, J_t_n, est.filter_bound, est.change_bound, half
        )
        self.delta_hat = claim.prediction
        M_dot = None if self.M_prev is None or not dt_step > 0 else (terms.M - self.M_prev) / dt_step
        self.M_prev = terms.M
        eps = np.zeros(6)
        eps[0] = est.eps
        return lam, RobustCycle(claim, M_dot), self.prologue.soft_min.tightened(eps)

    def certify(self, res: TorqueResult, R: Rows, lambda_I, cycle) -> None:
        """The cycle's certificate (derivation note D28) and what it rests on, into res."""
        if not self.robust:
            res.uncertified = torque_certificate(res.status, False)
            res.force_estimate = float(self.plane.n_s_I @ lambda_I[:3])
            return
        est: ForceEstimate = self.force
        res.force_estimate, res.force_bound = est.f_hat, est.eps
        res.disturbance_bound = cycle.claim.hull(self.M_prev)
        res.uncertified = torque_certificate(
            res.status, True, res.margin_capped, self.held, est.evidence, R.b_k
        )
        if self.delay is not None and self.delay.late_before:  # an earlier command's hold claim (D32)
            res.uncertified |= Uncertified.DELAY
        if self.delay is not None and self.tracker.accel_within is False:  # the inertia cap's assumption
            res.uncertified |= Uncertified.DISTURBANCE  # (D32), checked one period late as D30's claim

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

    def hold_at(self, t, status: ControlStatus, qp_status: str) -> TorqueResult:
        """hold() as the cycle's command at the tick t (on the timeline of the free-running graph)."""
        return self.issued(self.hold(status, qp_status), t, time.perf_counter())

    def hold(self, status: ControlStatus, qp_status: str) -> TorqueResult:
        """The previous accepted tau (or zero), flagged: inputs unusable, the model is not evaluated."""
        res = _unsolved(self.tau_prev.copy(), status, qp_status, slack=np.full(self.n_rows, np.nan))
        res.uncertified = status_flags(status) | (Uncertified(0) if self.robust else Uncertified.NOT_ROBUST)
        return res

    def step(
        self, t, q, zeta, lambda_I, zeta_r, zeta_r_dot, state_age: float = 0.0, late: bool = False
    ) -> TorqueResult:
        """One cycle at the tick t (s) on the state of time t - state_age. late: a deadline of this layer
        was missed since its last cycle (the free-running graph's tick counter, derivation note D32)."""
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
            and math.isfinite(state_age)
            and all_finite(q, zeta, lambda_I, zeta_r, zeta_r_dot)
        )
        if not finite:
            res = self.hold(ControlStatus.NONFINITE_INPUT, "rejected:nonfinite_input")
            return self.issued(res, t, t0)
        # integral of the velocity error (rectangle rule over the controller period)
        dt_step = 0.0 if self.t_last is None else t - self.t_last
        if self.t_last is not None and t > self.t_last:
            sigma = self.sigma + (t - self.t_last) * (zeta - zeta_r)
            self.sigma = np.minimum(np.maximum(sigma, -self.sigma_max), self.sigma_max)  # = np.clip, cheaper
        self.t_last = t
        robust_cycle = None
        measured_xi = None
        lag = self.dt  # s from the rows' state to the end of the command's hold (the QP fallback's, D17)
        t_state = t - state_age  # the state's time (= t in the synchronous loop)
        try:
            terms = self.terms(t_state, q, zeta)
            if self.robust:  # derivation notes D29, D30
                applied = self.applied_input(t_state)
                lambda_I, robust_cycle, soft_min = self.robust_inputs(
                    t_state, zeta, lambda_I, terms, dt_step, applied
                )
                t_rows = t
                if self.timeline is not None:  # the free-running graph: at the application (D32)
                    delay = self.delay_cycle(t, state_age, late)
                    self.delay = delay
                    measured_xi = (zeta - zeta_r) / self.prologue.rho
                    known = bool(self.timeline.schedule(int(round(t_state / NS)), delay.d_mid))
                    if known:
                        q, zeta, t_rows, terms, robust_cycle, soft_min = self.predicted(
                            q, zeta, t_state, lambda_I, terms, robust_cycle, soft_min, delay
                        )
                    lag = delay.hold if known else delay.lead_hi + delay.hold
                    # the damping fallback (D32): beyond the design, the schedule unknown, or no delay of
                    # this layer's commands measured yet (the start: the first command's lead is only
                    # known to lie in [0, max_delay], and the start state's error over it can leave no
                    # certifiable energy row)
                    if delay.exceeded or not known or not self.timeline.measured:
                        res = self.damping(terms, lambda_I, zeta, zeta_r, lag)
                        res.xi = measured_xi
                        return self.issued(res, t, t0)
                R = self.rows(t_rows, zeta, lambda_I, zeta_r, zeta_r_dot, terms, robust_cycle, soft_min)
            else:
                if self.observer is not None:  # derivation note D26
                    hJ_now = terms.c + terms.d + terms.g + terms.J.T @ lambda_I
                    self.delta_hat = self.observer.update(t, terms.M, zeta, self.tau_cmd, hJ_now).copy()
                R = self.rows(t, zeta, lambda_I, zeta_r, zeta_r_dot, terms)
        except Exception as ex:  # noqa: BLE001 - never raise in the loop
            res = self.hold(ControlStatus.MODEL_ERROR, f"fallback:model_error:{type(ex).__name__}")
            return self.issued(res, t, t0)
        if self.qp is None:  # built once; the weights are frozen at the first configuration
            self.build_qp(terms.M)
        t1 = time.perf_counter()
        res = self.solve_rows(R)
        if res.status is ControlStatus.QP_FAILED:  # no checked solution: damping toward zeta_r (D17)
            res.tau = self.damping_tau(terms, lambda_I, zeta, zeta_r, lag)
        t2 = time.perf_counter()
        res.delta_hat = self.delta_hat
        self.certify(res, R, lambda_I, robust_cycle)
        res.solve_time_s = t2 - t1
        if measured_xi is not None:  # the predicted state's rows, the measured state's velocity error
            res.xi = measured_xi
            res.b_v = 0.5 * (1.0 - float(measured_xi @ measured_xi))  # paper eq. (24)
        return self.issued(res, t, t0)

    def issued(self, res: TorqueResult, t, t0) -> TorqueResult:
        """The cycle's command out: held until the next, and on the timeline under its stamp with the
        delay bound its cycle assumed (D32)."""
        self.tau_cmd = res.tau
        if self.timeline is not None and math.isfinite(t):
            assumed = math.inf if self.delay is None else self.delay.lead_hi - self.delay.state_age
            self.timeline.issue(int(round(t / NS)), res.tau, assumed)
            res.delay = self.delay
            self.delay = None
        res.step_time_s = time.perf_counter() - t0
        return res

    # ------------------------------------------------------------ the free-running graph (D32)
    def applied_input(self, t_state):
        """What acted over the last period: None in the synchronous loop (the held command), else the
        timeline's (mean, half-width) between the last state and this one, (None, None) if unknown."""
        if self.timeline is None:
            return None
        s_ns = int(round(t_state / NS))
        prev, self.state_ns = self.state_ns, s_ns
        if prev is None or not s_ns > prev:
            return (None, None) if prev is not None else None
        got = self.timeline.mean_input(prev, s_ns)
        return (None, None) if got is None else got

    def delay_cycle(self, t, state_age, late) -> DelayCycle:
        """The lead from the state to this command's application, its hold, and whether the design covers
        them (derivation note D32)."""
        d_lo, d_hi = self.timeline.delay_bounds()
        if not self.timeline.measured:  # the design's lag from the state, before anything was measured
            d_lo, d_hi = 0.0, max(0.0, self.max_delay - state_age)
        # a command acts after its state was taken (it is computed from it): a state newer than the tick
        # (negative age: a late tick on a busy machine) cannot make the lead negative
        lead_lo = max(0.0, state_age + d_lo)
        lead_hi = max(lead_lo, state_age + d_hi)
        hold = self.dt + (d_hi - d_lo)
        exceeded = bool(late or lead_hi > self.max_delay + 1e-12)
        late_before = self.timeline.take_late() > 0  # a command of an earlier cycle started late
        return DelayCycle(
            lead_lo, lead_hi, 0.5 * (d_lo + d_hi), hold, exceeded, bool(late), late_before, float(state_age)
        )

    def predicted(self, q, zeta, t_state, lambda_I, terms, cycle: RobustCycle, soft_min, delay: DelayCycle):
        """The state at this command's application predicted with the nominal model and the commands
        already sent (predictor feedback), the claim over the lead and the hold, the start's velocity error
        bound and the force bounds tightened by the contact's change over the lead (derivation note D32).
        Returns (q, zeta, t, terms, RobustCycle, soft_min) at the application."""
        s_ns = int(round(t_state / NS))
        inputs = self.timeline.schedule(s_ns, delay.d_mid)
        lead = 0.5 * (delay.lead_lo + delay.lead_hi)
        q_p, zeta_p = predict_state(self.model, q, zeta, s_ns, lead, inputs, self.delta_hat, lambda_I)
        t_a = t_state + lead
        terms_p = self.terms(t_a, q_p, zeta_p)
        M_inv = solve(terms_p.M, np.eye(N_DOF))
        claim = cycle.claim
        # the disturbance's change from the measured interval (its midpoint half a period before the state)
        # to each instant of the lead and of the hold: the design's per-period change per period of shift
        # (at least sqrt of it below one period: the gusts' random walk), averaged over the interval, since
        # the velocity error is its integral (the claim's change parts are linear in the multiple, the
        # inertia part's cap concave: the mean's claim bounds the integral)
        n_lead = mean_shift_periods(0.5, 0.5 + delay.lead_hi / self.dt)
        # the hold lies in [lead_lo, lead_hi + dt] (this command starts at lead_lo at the earliest, the next
        # at a period + lead_hi at the latest), an interval of the hold's length
        n0 = 0.5 + delay.lead_lo / self.dt
        n_hold = mean_shift_periods(n0, n0 + delay.hold / self.dt)
        hJd = terms_p.c + terms_p.d + terms_p.g + lambda_I @ terms_p.J + self.delta_hat

        def accel(tau):  # the nominal acceleration under tau at the prediction (0: the plant held)
            return np.zeros(N_DOF) if tau is None else M_inv @ (tau - hJd)

        spread = delay.lead_hi - delay.lead_lo
        dz = delay.lead_hi * claim.over(n_lead).accel_bound(M_inv)  # the disturbance over the lead
        dz = dz + 0.5 * spread * np.abs(accel(inputs[-1][1] if inputs else self.tau_cmd))  # this one's start
        for (_, a), (_, b) in zip(inputs[:-1], inputs[1:]):  # when the pending ones start
            dz = dz + 0.5 * spread * np.abs(accel(b) - accel(a))
        v_n = float(self.plane.n_s_I @ (terms.J[:3] @ zeta))
        eps = np.zeros(6)
        eps[0] = self.force.eps + self.prologue.dphi_hi * abs(v_n) * delay.lead_hi
        robust = RobustCycle(claim.over(n_hold), cycle.M_dot, delay.hold, dz)
        return q_p, zeta_p, t_a, terms_p, robust, self.prologue.soft_min.tightened(eps)

    def damping_tau(self, terms, lambda_I, zeta, zeta_r, lag) -> np.ndarray:
        """tau = h + J^T lambda + delta_hat - M (zeta - zeta_r) / (2 lag), in the actuator box: on the
        nominal model each xi_i is scaled by 1 - D / (2 lag) over a hold of D (derivation notes D17, D32)."""
        h = terms.c + terms.d + terms.g
        gain = 0.5 / max(lag, self.dt)
        return self.fallback_tau(h + self.delta_hat - terms.M @ ((zeta - zeta_r) * gain), lambda_I @ terms.J)

    def damping(self, terms, lambda_I, zeta, zeta_r, lag) -> TorqueResult:
        """The fallback beyond the design's delay or without a known schedule (derivation note D32), on
        the state predicted to the command's application (terms, zeta there; the measured state when the
        commands acting are unknown): tau = h + J^T lambda + delta_hat - M (zeta - zeta_r) / (2 lag) on the
        nominal model, in the actuator box; lag (s): the longest time from that state to the end of the
        command's hold. On the nominal model, a hold of D scales each xi_i by 1 - D / (2 lag): |xi_i|
        decreases for every hold up to 4 lag; from the measured state (lag including the lead) each xi_i
        obeys xi_i' = -xi_i(t - d) / (2 lag), which decays for any d < pi lag (k d < pi / 2)."""
        tau = self.damping_tau(terms, lambda_I, zeta, zeta_r, lag)
        res = _unsolved(tau, ControlStatus.DELAYED, "fallback:delayed", slack=np.full(self.n_rows, np.nan))
        res.delta_hat = self.delta_hat
        est = self.force
        res.force_estimate, res.force_bound = est.f_hat, est.eps
        res.uncertified = Uncertified.DELAY | EVIDENCE[est.evidence]
        if self.held is False:
            res.uncertified |= Uncertified.DISTURBANCE
        return res

    def build_qp(self, M):
        """The persistent TorqueQP with W = diag(1/M_ii) of this M (derivation note D15) or I."""
        W = 1.0 / np.diag(M) if self.weighting is QPWeighting.INERTIA else np.ones(N_DOF)
        self.W_inv = 1.0 / W
        z_scale = self.row_strategy.z_scale(self.W_inv, self.qp_args[0].shape[1])
        self.qp = TorqueQP(*self.qp_args, W_diag=W, n_rows=self.n_rows, z_scale=z_scale, **self.qp_kw)

    def check(self, x, N: NormalisedRows, slack_upper=None) -> RowCheck | None:
        """Re-check every row on the returned tau (derivation note D17). None if x is unusable. N.s_floor:
        slack of rows the solver did not see (no tau-coefficients, D27). slack_upper: the slacks' upper
        bounds of this solve (0: a hard row, D24)."""
        if x is None or not math.isfinite(float(x.sum())):
            return None
        nz = self.qp.nz
        z, s = x[:nz], np.maximum(x[nz:], 0.0)
        if slack_upper is not None:  # the slack box is exact: OSQP's tolerance residue is not slack (D24)
            s = np.minimum(s, slack_upper)
        if N.s_floor is not None:
            s = np.maximum(s, N.s_floor)
        tau = z[:N_DOF].copy() if self.qp.g_is_identity else self.qp.G @ z  # G is (N_DOF, nz)
        margin_n = N.an @ tau - N.ln_true  # normalised rows (-inf if off -> +inf margin)
        residual = 0.0
        on = self.row_strategy.layout.on
        for j, (m_j, s_j) in enumerate(zip(margin_n.tolist(), s.tolist())):
            if on[j]:
                residual = max(residual, -(m_j + s_j))
        cz, n_at_box = None, 0
        if self.qp.has_box:
            cz = self.qp.C_box @ z
            gap = np.minimum(cz - self.z_lo, self.z_hi - cz)  # distance to the nearer bound (< 0: violated)
            residual = max(residual, -float(gap.min()))
            n_at_box = int(np.count_nonzero(gap < 1e-7))
        return RowCheck(float(residual), z, s, tau, margin_n, cz, n_at_box)

    def solve_rows(self, R: Rows) -> TorqueResult:
        """The QP on one cycle's rows: the row set's normalisation, its solve stages, the TorqueResult."""
        N = self.row_strategy.normalised(R.tau_des, R.a, R.l, self.W_inv)
        if not (math.isfinite(float(N.an.sum() + R.tau_des.sum())) and not np.isnan(N.ln_true).any()):
            return self.fallback(R, "fallback:nonfinite_rows", slack=np.full(self.n_rows, np.nan))
        return self.torque_result(R, N, self.solve_stages(R.tau_des, N))

    def solve_stages(self, tau_des, N: NormalisedRows) -> StagedSolution:
        """Solve with the row set's slack stages in order until one has a checked solution (derivation
        notes D17, D24): each solve's fast pass, re-solved tight if not accepted or its row check fails."""
        stages = self.row_strategy.stages
        status, it, chk, resolved = "not_run", 0, None, False
        try:
            for stage, slack_upper in enumerate(stages):
                last = stage == len(stages) - 1
                sol = self.qp.solve(tau_des, N.an, N.ln, slack_upper)
                it += int(sol.info.iter)
                resolved = False
                if str(sol.info.status) != "solved" and not last:
                    continue  # no solution with these rows hard: relax the next row (derivation note D24)
                if not self.qp.fast_pass_accepted(sol):
                    sol, resolved = self.qp.resolve_tight(), True
                    it += int(sol.info.iter)
                status, x = str(sol.info.status), sol.x
                chk = self.check(x, N, slack_upper) if status == "solved" else None
                if chk is not None and chk.residual > self.res_tol and not resolved:
                    sol, resolved = self.qp.resolve_tight(), True  # row check failed: tight re-solve
                    status, x = str(sol.info.status), sol.x
                    it += int(sol.info.iter)
                    chk = self.check(x, N, slack_upper) if status == "solved" else None
                if chk is not None or last:
                    break
        except Exception as ex:  # noqa: BLE001
            status, chk, resolved = f"osqp_exception:{type(ex).__name__}", None, False
        return StagedSolution(status, it, resolved, chk)

    def fallback(self, R: Rows, qp_status: str, **values) -> TorqueResult:
        """The fallback tau on these rows' terms, flagged QP_FAILED (ok = False)."""
        return _unsolved(
            self.fallback_tau(R.h, R.JtL), ControlStatus.QP_FAILED, qp_status, **values, **_reported(R)
        )

    def torque_result(self, R: Rows, N: NormalisedRows, sol: StagedSolution) -> TorqueResult:
        """The TorqueResult of the solve stages' outcome: the checked tau, its slack, active and relaxed
        rows and DegradedMode; the fallback if no stage was solved or the residual exceeds the tolerance."""
        if sol.check is None:
            return self.fallback(
                R,
                f"fallback:{sol.status}",
                iterations=sol.iterations,
                resolved=sol.resolved,
                slack=np.full(self.n_rows, np.nan),
            )
        residual, z, s, tau, margin_n, cz, nb = sol.check
        # one pass over the rows: physical slack, active rows (at their bound), relaxed rows (slack > 1e-7)
        layout = self.row_strategy.layout
        slack_list, active, relaxed_rows = [], [], []
        for name, s_j, m_j, na_j, on_j in zip(layout.names, s.tolist(), margin_n.tolist(), N.na, layout.on):
            if on_j:
                s_phys = s_j * na_j
                slack_list.append(s_phys)
                if m_j + s_j < 1e-7:
                    active.append(name)
                if s_phys > SLACK_TOLERANCE:
                    relaxed_rows.append(name)
            else:
                slack_list.append(0.0)
        slack_phys = np.array(slack_list)
        if nb:
            active.append(f"actuator_box:{nb}")
        row_margin = R.a @ tau - R.l
        if not layout.all_on:
            row_margin = np.where(layout.on_mask, row_margin, np.inf)
        if residual > self.res_tol:
            res = self.fallback(
                R,
                f"fallback:residual {residual:.2e}",
                iterations=sol.iterations,
                slack=slack_phys,
                residual=residual,
                row_margin=row_margin,
                resolved=sol.resolved,
            )
            res.active = active
            return res
        self.tau_prev = tau.copy()
        thrust = cz[: self.n_thrusters] if self.act else None
        relaxed_rows = tuple(relaxed_rows)
        relaxed = bool(relaxed_rows)
        relaxed_mask = [v > SLACK_TOLERANCE for v in slack_list]
        return TorqueResult(
            tau=tau,
            status=ControlStatus.QP_RELAXED if relaxed else ControlStatus.OK,
            qp_status="solved_with_slack" if relaxed else "solved",
            relaxed_rows=relaxed_rows,
            degraded=self.row_strategy.degraded(relaxed_mask, R.margin_capped, R),
            margin_capped=R.margin_capped,
            ok=True,
            slack=slack_phys,
            iterations=sol.iterations,
            solve_time_s=0.0,
            active=active,
            residual=residual,
            thrust=thrust,
            row_margin=row_margin,
            resolved=sol.resolved,
            **_reported(R),
        )
