"""The robust row set of the torque QP (dynamic.row_set: robust; the default controller profile,
derivation notes D28-D31), pure numpy; a RowSetStrategy.

* One energy row on the TRACKING error z~ = zeta - zeta_r (derivation note D31; Molnar, Cosner,
  Singletary, Ubellacker, Ames, "Model-free safety-critical control", RA-L 2022), paper eq. (30) with the
  kinetic energy of z~ instead of zeta's:
      h_d = gamma_d b_k - 1/2 z~^T M z~,
      h_d_dot = gamma_d b_k_dot - z~^T tau + z~^T (h + J^T lambda + delta + M zeta_r_dot) - 1/2 z~^T M_dot z~,
  row (paper eq. (32a) with this h_d):
      -z~^T tau >= -a_d h_d - gamma_d b_k_dot - z~^T (h + J^T lambda + delta_pred + M zeta_r_dot)
                   + sup_err (-z~^T err) + 1/2 z~^T M_dot z~.
  At zeta = zeta_r it has no tau-coefficients and reads 0 >= -a_d gamma_d b_k - gamma_d grad b_k . e_dot,
  the kinematic layer's own condition on zeta_r (its clip keeps every b_i_dot >= -alpha_i b_i, D5): the
  row keeps its authority where the paper's energy row (on zeta) has none at rest (derivation note D12).
  h_d >= 0 implies b_k >= 0 (every task barrier) and bounds the tracking energy by gamma_d b_k.
* The sampled-data velocity rows per DOF of derivation note D27 (|xi_i(k+1)| <= r_i), their margin the
  disturbance claim's worst acceleration per DOF (derivation note D30) instead of |M^-1| delta_bar; at
  the first cycle (nothing measured yet) r_i = 1 (gamma = 1: one-step safety of the discrete CBF) and the
  margin may fill the interval: a DOF whose first-period margin mu_i exceeds 1 (the light wrist joints
  under the design's whole model error) is input-to-state safe for that period, |xi_i(t_1)| <= mu_i, the
  bound stated at load time (first_period_bound). Later, a margin that does not fit cap x r_i is capped
  and the cycle is not certified (MARGIN).
* delta_pred: the last period's disturbance (D30), in tau_des and in both rows' known part.
* One energy row instead of D27's three: the three had the same tau-direction (a = -zeta), so no
  priority between them could be realised (the row with the largest bound always bound); the relaxation
  order left is velocity rows over the energy row (dynamic.slack_priority_weights[0], [1]).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uvms_scenario.scenario import Scenario
from uvms_scenario.schema import N_DOF

from .linalg import solve
from .period_disturbance import DisturbanceClaim
from .prioritized_rows import DOF_NAMES, TASK_GROUPS, velocity_rows_with_margin
from .row_common import (
    CommonRowTerms,
    NormalisedRows,
    RowLayout,
    RowPrologue,
    Rows,
    metric_z_scale,
    normalised_in_metric,
)
from .status import DegradedMode

ROW_NAMES = (
    ("energy_cbf.tracking",)
    + tuple(f"velocity_cbf.{d}.upper" for d in DOF_NAMES)
    + tuple(f"velocity_cbf.{d}.lower" for d in DOF_NAMES)
)
N_ROWS = len(ROW_NAMES)
GROUP_MODES = (DegradedMode.FORCE, DegradedMode.POSITION, DegradedMode.ORIENTATION)


@dataclass(frozen=True, eq=False)
class RobustCycle:
    """What the robust rows take from the cycle beyond the shared terms."""

    claim: DisturbanceClaim  # the next period's disturbance: prediction and error set (D30)
    M_dot: np.ndarray | None  # (M_k - M_{k-1}) / dt, None at the first cycle
    # the free-running graph (derivation note D32): the longest hold of the command (s; None: one period)
    # and the per-DOF bound of the predicted state's velocity error at the command's start (m/s, rad/s)
    hold: float | None = None
    state_error: np.ndarray | None = None


def binding_group(e, soft_min) -> DegradedMode:
    """The task group of the smallest scaled barrier (the one the energy row protects first)."""
    M_lo, M_hi = np.asarray(soft_min.M_lo, float), np.asarray(soft_min.M_hi, float)
    scales = soft_min.scales if soft_min.scales is not None else ((M_lo + M_hi) / 2) ** 2
    b = (np.asarray(e, float) + M_lo) * (M_hi - np.asarray(e, float)) / scales
    i = int(np.argmin(b))
    return next(m for m, (_, idx) in zip(GROUP_MODES, TASK_GROUPS) if i in idx)


@dataclass(frozen=True, eq=False)
class RobustRows:
    prologue: RowPrologue
    layout: RowLayout
    slack_lin: np.ndarray
    dt: float
    gamma_v: float
    margin_cap: float
    alpha_v: float  # 1/s: velocity_cbf.alpha, gamma_v = min(1, alpha_v dt); over a hold H min(1, alpha_v H)
    first_bound: np.ndarray  # (10,) |xi_i| after the first period the rows state (>= 1; > 1: ISS, D30)
    tracking: bool = True  # the energy row on zeta - zeta_r (D31); False, an ablation: on zeta
    stages: tuple = (None,)
    identity: np.ndarray = field(default_factory=lambda: np.eye(N_DOF), repr=False)

    @classmethod
    def of(
        cls, scenario: Scenario, prologue: RowPrologue, vel_on: bool, en_on: bool, first_bound=None
    ) -> RobustRows:
        dy = scenario.dynamic
        w = dy.slack_priority_weights  # [velocity, force, position, orientation]: velocity over energy
        dt = 1.0 / float(scenario.rates.controller_hz)
        n_vel = N_ROWS - 1
        return cls(
            prologue=prologue,
            layout=RowLayout(ROW_NAMES, (bool(en_on),) + (bool(vel_on),) * n_vel),
            slack_lin=np.array([float(w[1])] + [float(w[0])] * n_vel),
            dt=dt,
            gamma_v=min(1.0, float(dy.velocity_cbf.alpha) * dt),
            margin_cap=float(dy.velocity_cbf.margin_cap),
            alpha_v=float(dy.velocity_cbf.alpha),
            first_bound=np.ones(N_DOF) if first_bound is None else np.asarray(first_bound, float),
            tracking=bool(dy.robust.tracking_energy),
        )

    def rows(self, c: CommonRowTerms, zeta, lambda_I, zeta_r, zeta_r_dot, terms, cycle=None) -> Rows:
        p = self.prologue
        M = terms.M
        claim = cycle.claim
        # the tracking error z~ (D31); the ablation on zeta is the same row with zeta_r = zeta_r_dot = 0
        et = zeta - zeta_r if self.tracking else zeta
        ff = zeta_r_dot if self.tracking else np.zeros(N_DOF)
        h_d = p.gamma_d * c.b_k - 0.5 * et @ M @ et  # paper eq. (30) on z~, derivation note D31
        e_dot = p.error_rates(c, terms, c.grad_e[0])  # paper eq. (9) at zeta, worst-case Phi' (D11)
        b_k_dot = float(c.grad_e @ e_dot)
        l_d = (  # paper eq. (32a) with h_d on z~, derivation note D31
            -p.a_d * h_d
            - p.gamma_d * b_k_dot
            - et @ (c.hJd + M @ ff)
            + claim.power_bound(et, M)
            + (0.5 * et @ cycle.M_dot @ et if cycle.M_dot is not None else 0.0)
        )
        M_inv = solve(M, self.identity)
        accel = claim.accel_bound(M_inv)
        hold, gamma = self.dt, self.gamma_v
        if cycle.hold is not None:  # the free-running graph (derivation note D32)
            hold = cycle.hold
            gamma = min(1.0, self.alpha_v * hold)  # the discrete CBF's rate over the hold's length
            dz = cycle.state_error
            # h_d at the true start state is at least h_d here less |z~^T M dz| + 1/2 dz^T |M| dz
            l_d += p.a_d * float(np.abs(M @ et) @ dz + 0.5 * dz @ np.abs(M) @ dz)
            accel = accel + dz / hold  # the start's velocity error as a margin over the hold
        vel = velocity_rows_with_margin(  # derivation note D27 with the claim's margin (D30)
            M_inv,
            c.hJd,
            zeta,
            zeta_r,
            zeta_r_dot,
            p.rho,
            hold,
            accel,
            1.0 if claim.first else gamma,
            1.0 if claim.first else self.margin_cap,
        )
        # the first period: a margin beyond the interval (r = 1) leaves the prediction at 0 and
        # |xi_i| <= mu_i, the bound stated at load time (first_bound, derivation note D30); only a larger
        # one is a capped margin
        capped = vel.mu_required > self.first_bound + 1e-9 if claim.first else vel.margin_capped
        a = np.empty((N_ROWS, N_DOF))
        np.negative(et, out=a[0])
        a[1:] = vel.a
        return Rows(
            tau_des=c.tau_des,
            a=a,
            l=np.concatenate([[l_d], vel.l]),
            xi=c.xi,
            b_v=c.b_v,
            b_d=float(h_d),
            b_k=c.b_k,
            b_k_dot=b_k_dot,
            e=c.e,
            h=c.h,
            JtL=c.JtL,
            margin_capped=capped,
            energy_mode=binding_group(c.e, p.soft_min),
        )

    def normalised(self, tau_des, a, l, W_inv) -> NormalisedRows:
        """In the QP's metric u = W^1/2 tau (derivation note D27)."""
        return normalised_in_metric(self.layout.on_mask, tau_des, a, l, W_inv)

    def z_scale(self, W_inv, nz: int) -> np.ndarray:
        return metric_z_scale(W_inv, nz)

    def degraded(self, relaxed: list, margin_capped: np.ndarray, rows: Rows | None = None) -> DegradedMode:
        """VELOCITY if a velocity row needed slack, else the energy row's binding group if it did, else
        VELOCITY_MARGIN if a margin was capped."""
        if any(relaxed[1:]):
            return DegradedMode.VELOCITY
        if relaxed[0]:
            return rows.energy_mode if rows is not None else DegradedMode.FORCE
        return DegradedMode.VELOCITY_MARGIN if bool(margin_capped.any()) else DegradedMode.NONE
