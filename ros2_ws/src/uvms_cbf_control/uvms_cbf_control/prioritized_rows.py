"""The prioritized CBF row set of the torque QP (dynamic.row_set: prioritized, derivation note D27).

The paper's two rows (velocity CBF on ||xi||, energy CBF on the soft-min of all six task barriers) are
replaced by rows that can be relaxed one task group at a time and that hold at the controller's
sample rate:

* Energy rows per task group g in (force, position, orientation), paper eqs. (30), (32a) with b_k
  restricted to the group's barriers: b_d,g = -1/2 zeta^T M zeta + gamma_d b_k,g. Each keeps its group's
  barriers >= 0 (b_d,g >= 0 => b_k,g >= 0); all three together keep every barrier, as the paper's row.
* Sampled-data velocity rows per DOF i (derivation note D27 replaces paper eq. (24)'s continuous-time
  row on ||xi||): with zero-order hold over the period dt,
      xi_i(k+1) = xi_i + (dt / rho_i) (M^-1 (tau - h - J^T lambda - delta_hat) - zeta_r_dot)_i - w_i,
      |w_i| <= mu_i = (dt / rho_i) |M^-1|_i . delta_bar,
  and the discrete-time CBF h(k+1) >= (1 - gamma) h(k) on h = 1 - xi_i^2 (gamma = alpha_v dt) is the
  interval |xi_i(k+1)| <= r_i = sqrt(1 - (1 - gamma)(1 - xi_i^2)): two linear rows in tau per DOF,
  continuous in the state (no sign switching, hence no chattering of the light wrist joints).
  The robust margin mu_i is used up to cap x r_i: beyond that the interval would be empty at ANY tau
  (the worst-case disturbance moves xi_i by more than the interval in one period); the DOF is then
  reported as margin_capped (its robust guarantee is not kept at this rate), not turned into slack.

The QP is solved in u = W^1/2 tau (TorqueQP z_scale) with every row normalised to unit norm in u, and
the rows are relaxed in one solve, in the order of their slack weights (dynamic.slack_priority_weights).

Pure numpy; every function returns new arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uvms_scenario.scenario import Scenario
from uvms_scenario.schema import N_DOF

from .errors import SoftMinBarrier
from .linalg import solve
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

# Task groups of the energy rows, in priority order (highest first): indices into e = (f, y, z, o1, o2, o3).
TASK_GROUPS = (("force", (0,)), ("position", (1, 2)), ("orientation", (3, 4, 5)))
DOF_NAMES = ("u", "v", "w", "p", "q", "r", "joint_1", "joint_2", "joint_3", "joint_4")
# The mode a cycle is in when a row of the group needs slack (higher = more severe, relaxed last).
GROUP_PRIORITY = (DegradedMode.FORCE, DegradedMode.POSITION, DegradedMode.ORIENTATION)
ROW_NAMES = (
    tuple(f"energy_cbf.{name}" for name, _ in TASK_GROUPS)
    + tuple(f"velocity_cbf.{d}.upper" for d in DOF_NAMES)
    + tuple(f"velocity_cbf.{d}.lower" for d in DOF_NAMES)
)
N_ENERGY = len(TASK_GROUPS)
N_ROWS = len(ROW_NAMES)
ROW_PRIORITY = GROUP_PRIORITY + (DegradedMode.VELOCITY,) * (N_ROWS - N_ENERGY)


def slack_weights(weights_by_priority) -> np.ndarray:
    """Linear slack weight of every row from {DegradedMode: weight} (dynamic.slack_priority_weights)."""
    return np.array([float(weights_by_priority[p]) for p in ROW_PRIORITY])


def degraded_mode(relaxed: np.ndarray, margin_capped: bool) -> DegradedMode:
    """The most severe mode of a cycle: the highest priority among the relaxed rows (bool (N_ROWS,)),
    else VELOCITY_MARGIN if a robust velocity margin was capped, else NONE."""
    modes = [p for p, r in zip(ROW_PRIORITY, relaxed.tolist()) if r]
    if modes:
        return max(modes)
    return DegradedMode.VELOCITY_MARGIN if margin_capped else DegradedMode.NONE


@dataclass(frozen=True)
class SampledVelocityRows:
    """The 2 n velocity rows: a (2n, n) tau-coefficients, l (2n,) bounds (a tau >= l), and per DOF the
    prediction without tau, the interval radius r, the robust margin mu required and used."""

    a: np.ndarray
    l: np.ndarray
    r: np.ndarray
    mu_required: np.ndarray
    mu_used: np.ndarray

    @property
    def margin_capped(self) -> np.ndarray:
        return self.mu_required > self.mu_used


def sampled_velocity_rows(
    M_inv, hJd, zeta, zeta_r, zeta_r_dot, rho, dt, delta_bar, gamma, cap
) -> SampledVelocityRows:
    """Rows of |xi_i(k+1)| <= r_i for every DOF i (derivation note D27) against a per-DOF box
    |delta_j| <= delta_bar_j: velocity_rows_with_margin with the acceleration bound |M^-1| delta_bar."""
    return velocity_rows_with_margin(
        M_inv,
        hJd,
        zeta,
        zeta_r,
        zeta_r_dot,
        rho,
        dt,
        np.abs(M_inv) @ np.asarray(delta_bar, float),
        gamma,
        cap,
    )


def velocity_rows_with_margin(
    M_inv, hJd, zeta, zeta_r, zeta_r_dot, rho, dt, accel_bound, gamma, cap
) -> SampledVelocityRows:
    """Rows of |xi_i(k+1)| <= r_i for every DOF i (derivation note D27), a tau >= l form:
    upper: -p_i tau >= c_i + mu_i - r_i,  lower: p_i tau >= -r_i + mu_i - c_i,
    p_i = (dt/rho_i) M^-1_i, c_i = xi_i - (dt/rho_i)(M^-1_i . hJd + zeta_r_dot_i),
    mu_i = (dt/rho_i) accel_bound_i: the disturbance's worst acceleration of DOF i over the period.
    gamma: the discrete-time CBF rate, a scalar or one per DOF."""
    rho = np.asarray(rho, float)
    xi = (np.asarray(zeta, float) - np.asarray(zeta_r, float)) / rho
    k = dt / rho
    n = len(k)
    # a = [-p; p] written in place (no stacking copies); -p = M_inv * (-k) exactly (negation is exact)
    a = np.empty((2 * n, M_inv.shape[1]))
    p = np.multiply(M_inv, k[:, None], out=a[n:])
    np.negative(p, out=a[:n])
    c = xi - k * (M_inv @ hJd + np.asarray(zeta_r_dot, float))
    mu = k * accel_bound
    r = np.sqrt(np.maximum(0.0, 1.0 - (1.0 - gamma) * (1.0 - xi * xi)))
    mu_used = np.minimum(mu, cap * r)
    l = np.concatenate([c + mu_used - r, -r + mu_used - c])
    return SampledVelocityRows(a=a, l=l, r=r, mu_required=mu, mu_used=mu_used)


class GroupBarriers:
    """Soft-min barrier b_k,g and its gradient over the task errors of each group (paper eq. (28) on the
    group's scaled barriers, derivation note D10)."""

    def __init__(self, M_lo, M_hi, eta, scales):
        M_lo, M_hi, scales = (np.asarray(x, float) for x in (M_lo, M_hi, scales))
        self.groups = [np.array(idx) for _, idx in TASK_GROUPS]
        self.soft_mins = [SoftMinBarrier(M_lo[i], M_hi[i], float(eta), scales[i]) for i in self.groups]

    def __call__(self, e):
        """[(b_k,g, grad_e,g (6,) zero outside the group)] per group, in TASK_GROUPS order."""
        e = np.asarray(e, float)
        out = []
        for idx, sm in zip(self.groups, self.soft_mins):
            b, g = sm(e[idx])
            grad = np.zeros(6)
            grad[idx] = g
            out.append((b, grad))
        return out

    def stacked(self, e):
        """The same as arrays: b_k,g (n_groups,) and the gradients as rows of one (n_groups, 6) matrix."""
        e = np.asarray(e, float)
        b = np.empty(len(self.groups))
        grad = np.zeros((len(self.groups), 6))
        for j, (idx, sm) in enumerate(zip(self.groups, self.soft_mins)):
            b[j], grad[j, idx] = sm(e[idx])
        return b, grad


@dataclass(frozen=True, eq=False)
class PrioritizedRows:
    """Energy rows per task group, then the sampled-data velocity rows (derivation note D27); a
    RowSetStrategy."""

    prologue: RowPrologue
    layout: RowLayout
    slack_lin: np.ndarray  # slack_weights of dynamic.slack_priority_weights
    dt: float  # the controller period
    gamma_v: float  # discrete-time CBF rate of the velocity rows
    margin_cap: float  # dynamic.velocity_cbf.margin_cap
    group_barriers: GroupBarriers
    stages: tuple = (None,)  # one solve: the priority weights order the relaxation (derivation note D27)
    identity: np.ndarray = field(default_factory=lambda: np.eye(N_DOF), repr=False)

    @classmethod
    def of(cls, scenario: Scenario, prologue: RowPrologue, vel_on: bool, en_on: bool) -> PrioritizedRows:
        dy = scenario.dynamic
        w = dy.slack_priority_weights
        dt = 1.0 / float(scenario.rates.controller_hz)
        sm = prologue.soft_min
        return cls(
            prologue=prologue,
            layout=RowLayout(ROW_NAMES, (bool(en_on),) * N_ENERGY + (bool(vel_on),) * (N_ROWS - N_ENERGY)),
            slack_lin=slack_weights(
                {
                    DegradedMode.VELOCITY: w[0],
                    DegradedMode.FORCE: w[1],
                    DegradedMode.POSITION: w[2],
                    DegradedMode.ORIENTATION: w[3],
                }
            ),
            dt=dt,
            gamma_v=min(1.0, float(dy.velocity_cbf.alpha) * dt),
            margin_cap=float(dy.velocity_cbf.margin_cap),
            group_barriers=GroupBarriers(sm.M_lo, sm.M_hi, sm.eta, sm.scales),
        )

    def rows(self, c: CommonRowTerms, zeta, lambda_I, zeta_r, zeta_r_dot, terms, cycle=None) -> Rows:
        """Energy rows per task group, then the velocity rows, on the prologue's terms c."""
        p = self.prologue
        b_g, grad_g = self.group_barriers.stacked(c.e)
        e_dot = p.error_rates(c, terms, grad_g[0, 0])  # worst-case Phi' of the force group, D11
        # energy rows: paper eqs. (30), (32a) per group (the same a = -zeta; derivation note D27)
        common_l = p.energy_row_common(zeta, lambda_I, terms, c)
        l_energy = -p.a_d * (-c.KE + p.gamma_d * b_g) + common_l - p.gamma_d * (grad_g @ e_dot)
        vel = sampled_velocity_rows(
            solve(terms.M, self.identity),  # M^-1, once per step: every velocity row is a row of it
            c.hJd,
            zeta,
            zeta_r,
            zeta_r_dot,
            p.rho,
            self.dt,
            p.delta_bar_rows,
            self.gamma_v,
            self.margin_cap,
        )
        a = np.empty((N_ROWS, N_DOF))
        np.negative(zeta, out=a[0])
        a[1:N_ENERGY] = a[0]
        a[N_ENERGY:] = vel.a
        return Rows(
            tau_des=c.tau_des,
            a=a,
            l=np.concatenate([l_energy, vel.l]),
            xi=c.xi,
            b_v=c.b_v,  # paper eq. (24), reported
            b_d=c.b_d,
            b_k=c.b_k,
            b_k_dot=float(c.grad_e @ e_dot),
            e=c.e,
            h=c.h,
            JtL=c.JtL,
            margin_capped=vel.margin_capped,
        )

    def normalised(self, tau_des, a, l, W_inv) -> NormalisedRows:
        """Rows scaled to unit norm in the QP's metric u = W^1/2 tau (derivation note D27)."""
        return normalised_in_metric(self.layout.on_mask, tau_des, a, l, W_inv)

    def z_scale(self, W_inv, nz: int) -> np.ndarray:
        """Solve in u = W^1/2 tau (derivation note D27)."""
        return metric_z_scale(W_inv, nz)

    def degraded(self, relaxed: list, margin_capped: np.ndarray, rows: Rows | None = None) -> DegradedMode:
        return degraded_mode(np.array(relaxed), bool(margin_capped.any()))
