"""The paper's CBF row set of the torque QP (dynamic.row_set: paper, the default; paper Theorem 1).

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

The rows are normalised to unit tau-norm for the solver (OSQP's equilibration is computed once at
setup). The linear slack weight does NOT make the penalty exact on this model (derivation note D24);
dynamic.slack_policy = staged solves with the rows hard first and relaxes the velocity row, then both,
only when no solution keeps them (SLACK_STAGES).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uvms_scenario.scenario import Scenario, SlackPolicy
from uvms_scenario.schema import N_DOF

from .linalg import solve
from .row_common import CommonRowTerms, NormalisedRows, RowLayout, RowPrologue, Rows
from .status import DegradedMode

ROW_NAMES = ("velocity_cbf", "energy_cbf")
# Slack upper bounds [velocity, energy] of the solve stages (derivation note D24): both rows hard; the
# velocity row relaxed, the energy row (task error bounds, contact, force) hard; both relaxed. A stage runs
# only when the one before it has no solution, so slack appears only when the rows cannot all hold.
SLACK_STAGES = ((0.0, 0.0), (math.inf, 0.0), (math.inf, math.inf))
N_ROWS = len(ROW_NAMES)
# The mode a relaxed paper row puts the cycle in: its energy row carries every task bound, so its
# relaxation is reported as the most severe task group (force); derivation note D27.
PAPER_ROW_MODES = (DegradedMode.VELOCITY, DegradedMode.FORCE)


@dataclass(frozen=True, eq=False)
class PaperRows:
    """The paper's two rows [velocity, energy] (paper Theorem 1); a RowSetStrategy."""

    prologue: RowPrologue
    layout: RowLayout
    a_v: float  # the velocity CBF's class-K gain, paper eq. (32b)
    stages: tuple  # SLACK_STAGES of dynamic.slack_policy (derivation note D24)
    slack_lin: float  # dynamic.slack_weight_linear

    @classmethod
    def of(cls, scenario: Scenario, prologue: RowPrologue, vel_on: bool, en_on: bool) -> PaperRows:
        dy = scenario.dynamic
        on = (bool(vel_on), bool(en_on))
        if dy.slack_policy is SlackPolicy.PENALTY:
            stages = (SLACK_STAGES[2],)
        else:
            stages = SLACK_STAGES if on[0] and on[1] else (SLACK_STAGES[0], SLACK_STAGES[2])
        return cls(
            prologue=prologue,
            layout=RowLayout(ROW_NAMES, on),
            a_v=float(dy.velocity_cbf.alpha),
            stages=stages,
            slack_lin=float(dy.slack_weight_linear),
        )

    def rows(self, c: CommonRowTerms, zeta, lambda_I, zeta_r, zeta_r_dot, terms, cycle=None) -> Rows:
        """Rows [velocity, energy] on the prologue's terms c."""
        p = self.prologue
        # velocity CBF  # paper eqs. (24), (32b) (+ zeta_r_dot, derivation note D7)
        xr = c.xi / p.rho
        w = solve(terms.M, xr)
        l_v = -self.a_v * c.b_v - w @ c.hJd + p.delta_bar_rows @ np.abs(w) - xr @ zeta_r_dot
        # energy CBF  # paper eqs. (30), (32a) (+ contact, dissipation, derivation note D9)
        e_dot = p.error_rates(c, terms, c.grad_e[0])
        b_k_dot = float(c.grad_e @ e_dot)
        a = np.empty((N_ROWS, N_DOF))  # rows [a_v; a_d] = [-w; -zeta]
        np.negative(w, out=a[0])
        np.negative(zeta, out=a[1])
        l_d = (  # the terms of energy_row_common, summed in this order (the paper rows' numbers, bit for bit)
            -p.a_d * c.b_d
            - zeta @ terms.d
            - terms.g @ zeta
            - lambda_I @ c.x_dot_I
            - zeta @ c.delta_hat
            + p.delta_bar_rows @ np.abs(zeta)
            - p.gamma_d * b_k_dot
        )
        return Rows(
            tau_des=c.tau_des,
            a=a,
            l=np.array([l_v, l_d]),
            xi=c.xi,
            b_v=c.b_v,
            b_d=c.b_d,
            b_k=c.b_k,
            b_k_dot=b_k_dot,
            e=c.e,
            h=c.h,
            JtL=c.JtL,
        )

    def normalised(self, tau_des, a, l, W_inv=None) -> NormalisedRows:
        """Rows scaled to unit tau-norm (W_inv is not used: the paper's QP is posed in tau)."""
        on = self.layout.on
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
        return NormalisedRows(na, an, np.array(ln_true), ln, None)

    def z_scale(self, W_inv, nz: int) -> None:
        """None: the QP is solved in tau."""
        return None

    def degraded(self, relaxed: list, margin_capped=None, rows: Rows | None = None) -> DegradedMode:
        """PAPER_ROW_MODES of the relaxed rows, the most severe (derivation note D27)."""
        return max((m for m, r in zip(PAPER_ROW_MODES, relaxed) if r), default=DegradedMode.NONE)
