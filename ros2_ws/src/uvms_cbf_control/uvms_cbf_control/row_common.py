"""What both CBF row sets of the torque QP share (dynamic.row_set, derivation note D27): the per-cycle
prologue they build on, the values a row set hands to the solve, and the interface a row set implements
(paper_rows.PaperRows, prioritized_rows.PrioritizedRows).

tau_des (stabilising tracking law for zeta_r, computed torque on the NOMINAL model, measured lambda):
  tau_des = M (zeta_r_dot - K_v (zeta - zeta_r) - K_i sigma) + h + J^T lambda_I + delta_hat,
  sigma = int (zeta - zeta_r) dt (clamped to |sigma_i| <= sigma_max, kept by DynamicCBF).
  [ours] The integral term rejects the unmodelled, slowly varying current drag and the nominal/true
  parameter mismatch (buoyancy); without it the steady velocity error M^-1 delta / K_v drifts the task.
  delta_hat is the disturbance observer's estimate (zero without it, derivation note D26).

Both row sets use the same velocity error xi = rho^-1 (zeta - zeta_r), task errors e (paper eq. (8)),
soft-min barrier b_k (paper eq. (28)), energy barrier b_d = -1/2 zeta^T M zeta + gamma_d b_k (paper
eq. (30)) and the same error-rate map with the worst-case Phi' (derivation note D11).

Pure numpy; every method returns new values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple, Protocol

import numpy as np

from uvms_scenario.reference import Reference
from uvms_scenario.scenario import Scenario
from uvms_scenario.task import Plane, task_errors

from .errors import L_matrix, SoftMinBarrier, barrier_scales, task_error_rates
from .status import DegradedMode


class CommonRowTerms(NamedTuple):
    """The per-cycle quantities both row sets share (RowPrologue.common_rows)."""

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
    delta_hat: np.ndarray  # the disturbance estimate of this cycle (zero without the observer, D26)
    b_v: float  # 1/2 (1 - ||xi||^2), paper eq. (24)
    KE: float  # 1/2 zeta^T M zeta
    b_d: float  # -KE + gamma_d b_k, paper eq. (30)


class Rows(NamedTuple):
    """One cycle's rows of a row set: row j holds iff a[j] @ tau >= l[j]; and the values reported with
    the solve (RowSetStrategy.rows)."""

    tau_des: np.ndarray
    a: np.ndarray  # (n_rows, 10) raw tau-coefficients
    l: np.ndarray  # (n_rows,) raw lower bounds
    xi: np.ndarray
    b_v: float
    b_d: float
    b_k: float
    b_k_dot: float
    e: np.ndarray
    h: np.ndarray  # c + d + g (the fallback's tau, with JtL)
    JtL: np.ndarray
    margin_capped: np.ndarray | None = None  # prioritized, robust: (10,) velocity rows with a capped margin
    energy_mode: DegradedMode | None = None  # robust: the mode a relaxed energy row means (its binding group)


class NormalisedRows(NamedTuple):
    """Rows scaled to unit norm for the solver (RowSetStrategy.normalised)."""

    na: list  # each row's norm (1.0 for a row without tau-coefficients)
    an: np.ndarray  # (n_rows, 10) the scaled tau-coefficients
    ln_true: np.ndarray  # the scaled bounds of the rows that are on (-inf: off), what the check uses
    ln: object  # (n_rows,) the bounds the solver sees: as ln_true, far-away rows dropped (-inf)
    s_floor: np.ndarray | None  # slack of rows the solver does not see (derivation note D27); None: no such


@dataclass(frozen=True)
class RowLayout:
    """The rows of a row set: their names and which of them are on (the others are not enforced)."""

    names: tuple[str, ...]
    on: tuple[bool, ...]

    @cached_property
    def on_mask(self) -> np.ndarray:
        return np.array(self.on)

    @cached_property
    def all_on(self) -> bool:
        return all(self.on)


@dataclass(frozen=True, eq=False)
class RowPrologue:
    """The scenario's quantities both row sets build on, and the per-cycle terms computed from them."""

    plane: Plane
    reference: Reference
    K_v: np.ndarray
    K_i: np.ndarray
    rho: np.ndarray
    delta_bar_rows: np.ndarray  # the robust rows' per-DOF bound (delta_bar, or its estimate's, D26)
    soft_min: SoftMinBarrier  # b_k over all scaled barriers, paper eq. (28), derivation note D10
    dphi_lo: float
    dphi_hi: float
    a_d: float  # the energy CBF's class-K gain, paper eq. (32a)
    gamma_d: float  # the energy barrier's weight of b_k, paper eq. (30)

    @classmethod
    def of(
        cls, scenario: Scenario, plane: Plane, reference: Reference, delta_bar, dphi_bounds
    ) -> RowPrologue:
        """From the scenario; delta_bar the per-DOF bounds |delta_i| <= delta_bar_i."""
        dy = scenario.dynamic
        ob = dy.disturbance_observer
        M_lo, M_hi = scenario.M_lo, scenario.M_hi
        eta = float(dy.energy_cbf.eta)
        return cls(
            plane=plane,
            reference=reference,
            K_v=np.array(dy.K_v, float),
            K_i=np.array(dy.K_i, float),
            rho=np.array(dy.rho, float),
            # with the estimate, the bound of its error (derivation note D26)
            delta_bar_rows=np.array(delta_bar, float) * (ob.margin if ob.enabled else 1.0),
            soft_min=SoftMinBarrier(M_lo, M_hi, eta, barrier_scales(M_lo, M_hi)),
            dphi_lo=float(dphi_bounds[0]),
            dphi_hi=float(dphi_bounds[1]),
            a_d=float(dy.energy_cbf.alpha),
            gamma_d=float(dy.energy_cbf.gamma_d),
        )

    def common_rows(
        self, t, zeta, lambda_I, zeta_r, zeta_r_dot, terms, sigma, delta_hat, soft_min=None
    ) -> CommonRowTerms:
        """What both row sets build on: tau_des, xi, the task errors, their soft-min barrier, b_v, b_d.
        sigma: the integral of the velocity error; delta_hat: the disturbance estimate (D26); soft_min:
        the barrier of this cycle if not the prologue's (the robust rows' tightened one, D29)."""
        M, J = terms.M, terms.J
        h = terms.c + terms.d + terms.g
        JtL = lambda_I @ J  # J^T lambda_I
        hJ = h + JtL  # h + J^T lambda_I, in tau_des and in the velocity rows
        hJd = hJ + delta_hat  # + the disturbance estimate (zero without the observer, D26)
        dz = zeta - zeta_r
        tau_des = M @ (zeta_r_dot - self.K_v * dz - self.K_i * sigma) + hJd  # derivation note D14
        f = float(self.plane.n_s_I @ lambda_I[:3])
        f_d, f_d_dot, p_d_t, p_d_dot_t, R_d_IE, omega_d_I = self.reference.at(t)
        e = task_errors(f, terms.p_e_I, terms.R_IE, f_d, p_d_t, R_d_IE, self.plane)  # paper eq. (8)
        b_k, grad_e = (soft_min or self.soft_min)(e)  # paper eq. (28), derivation note D10
        x_dot_I = J @ zeta
        xi = dz / self.rho
        b_v = 0.5 * (1.0 - xi @ xi)  # paper eq. (24)
        KE = 0.5 * zeta @ M @ zeta
        b_d = -KE + self.gamma_d * b_k  # paper eq. (30)
        return CommonRowTerms(
            h,
            JtL,
            hJd,
            tau_des,
            xi,
            e,
            b_k,
            grad_e,
            x_dot_I,
            f_d_dot,
            p_d_dot_t,
            R_d_IE,
            omega_d_I,
            delta_hat,
            b_v,
            KE,
            b_d,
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
            - zeta @ c.delta_hat
            + self.delta_bar_rows @ np.abs(zeta)
        )


class RowSetStrategy(Protocol):
    """What a row set owns (dynamic.row_set, derivation note D27): its rows, their names and switches, how
    they are normalised for the solver, the solve stages, the QP's variable scaling and slack weights,
    and how relaxed rows map to a DegradedMode. Built once from the scenario and the RowPrologue."""

    prologue: RowPrologue
    layout: RowLayout
    stages: tuple  # slack upper bounds of each solve stage, run in order while none has a solution (D24)
    slack_lin: float | np.ndarray  # the linear slack weight(s) of the QP (TorqueQP slack_lin)

    def rows(self, c: CommonRowTerms, zeta, lambda_I, zeta_r, zeta_r_dot, terms, cycle=None) -> Rows:
        """The cycle's rows on the prologue's terms c; cycle: what a row set needs beyond them (the robust
        rows' RobustCycle; None for the others)."""
        ...

    def normalised(self, tau_des, a, l, W_inv) -> NormalisedRows:
        """The rows scaled for the solver; W_inv: 1 / W of the QP objective."""
        ...

    def z_scale(self, W_inv, nz: int) -> np.ndarray | None:
        """TorqueQP's z_scale (None: the solver works in z)."""
        ...

    def degraded(
        self, relaxed: list, margin_capped: np.ndarray | None, rows: Rows | None = None
    ) -> DegradedMode:
        """The cycle's DegradedMode from which rows needed slack (bool per row); rows: the cycle's Rows."""
        ...


def normalised_in_metric(on, tau_des, a, l, W_inv) -> NormalisedRows:
    """Rows scaled to unit norm in the QP's metric u = W^1/2 tau, so a row's multiplier is twice its
    violation whatever the inertia spread (derivation note D27). on: bool mask of the rows enforced."""
    na = np.sqrt((a * a) @ W_inv)
    small = na < 1e-9  # e.g. an energy row at zero tau-coefficients (derivation note D12): 0 >= l
    na[small] = 1.0
    an = a / na[:, None]
    an[small] = 0.0
    ln_true = np.where(on, l / na, -np.inf)
    far = -(1e3 + 10.0 * math.sqrt(float((tau_des * tau_des) @ (1.0 / W_inv))))
    # a row without tau-coefficients is not the solver's business: its slack is max(0, l) (D12, D27)
    ln = np.where((ln_true < far) | small, -np.inf, ln_true)
    s_floor = np.where(small & on, np.maximum(ln_true, 0.0), 0.0)
    return NormalisedRows(na.tolist(), an, ln_true, ln, s_floor)


def metric_z_scale(W_inv, nz: int) -> np.ndarray:
    """TorqueQP's z_scale for solving in u = W^1/2 tau: W^-1/2 on tau (its first len(W_inv) entries), 1 on
    the rest of z (derivation note D27)."""
    z_scale = np.ones(nz)
    z_scale[: len(W_inv)] = np.sqrt(W_inv)
    return z_scale
