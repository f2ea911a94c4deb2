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

Pure numpy; every function returns new arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import SoftMinBarrier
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
    """Rows of |xi_i(k+1)| <= r_i for every DOF i (derivation note D27), a tau >= l form:
    upper: -p_i tau >= c_i + mu_i - r_i,  lower: p_i tau >= -r_i + mu_i - c_i,
    p_i = (dt/rho_i) M^-1_i, c_i = xi_i - (dt/rho_i)(M^-1_i . hJd + zeta_r_dot_i)."""
    rho = np.asarray(rho, float)
    xi = (np.asarray(zeta, float) - np.asarray(zeta_r, float)) / rho
    k = dt / rho
    n = len(k)
    # a = [-p; p] written in place (no stacking copies); -p = M_inv * (-k) exactly (negation is exact)
    a = np.empty((2 * n, M_inv.shape[1]))
    p = np.multiply(M_inv, k[:, None], out=a[n:])
    np.negative(p, out=a[:n])
    c = xi - k * (M_inv @ hJd + np.asarray(zeta_r_dot, float))
    mu = k * (np.abs(M_inv) @ np.asarray(delta_bar, float))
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
