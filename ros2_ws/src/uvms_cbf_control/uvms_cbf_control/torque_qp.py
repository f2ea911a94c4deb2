"""The torque QP of the dynamic layer as one persistent OSQP problem (paper Theorem 1; the
formulation and the two-pass accuracy scheme are documented in uvms_cbf_control.dynamic_cbf).

Decision x = [z (nz), s (n_rows)]: z the QP variable (tau = G z), s the slacks of the CBF rows (2 rows
for the paper's row set, more for the prioritized one: derivation note D27). Fixed sparsity: CBF rows
dense in z, box rows C_box z; only q, the CBF-row coefficients and their lower bounds change between
solves (u changes only with the slack upper bounds of a staged solve), warm started.

z_scale (optional, fixed at construction): the solver works in z' = z / z_scale. With z_scale =
W^-1/2 on the tau part the objective becomes ||u - u_des||^2 (P = I) and a row normalised in the W^-1
metric has unit norm in u: the rows' Lagrange multipliers are then twice their violation in those units,
whatever the inertia spread (derivation note D27). solve() returns x in the original z coordinates.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import osqp
import scipy.sparse as sp


class QPSolution(NamedTuple):
    x: np.ndarray  # primal solution [z; s] (a copy)
    info: object  # the solver's info: status (str), status_polish, iter, ...


class LeanOSQP(osqp.OSQP):
    """osqp.OSQP (pinned version, requirements.txt) with a lean path for the per-period update and solve:
    osqp.OSQP.update re-reads constant('OSQP_INFTY') (an extension import and an enum table, ~15 us) and
    keeps a cache for adjoint derivatives, and solve() copies info and four solution vectors into
    namespaces; this loop needs only x and info, and no derivatives."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._infty = self.constant("OSQP_INFTY")

    def update_q_l_Ax(self, q, l, Ax, u=None):
        """update(q=q, l=l, Ax=Ax[, u=u]) without the derivative cache."""
        u = None if u is None else np.minimum(u, self._infty)
        self._solver.update_data_vec(q=q, l=np.maximum(l, -self._infty), u=u)
        self._solver.update_data_mat(P_x=None, P_i=None, A_x=Ax, A_i=None)

    def solve_x_info(self) -> QPSolution:
        """solve(raise_error=False) returning only (x, info)."""
        self._solver.solve()
        return QPSolution(self._solver.solution.x, self._solver.info)


class TorqueQP:
    """Persistent OSQP problem with fixed sparsity: CBF rows dense in z, box rows identity."""

    def __init__(
        self,
        G,
        C_box,
        z_lo,
        z_hi,
        reg_diag,
        slack_lin,
        slack_quad,
        eps_abs,
        eps_rel,
        max_iter,
        polishing,
        W_diag=None,
        eps_fast=None,
        check_termination=25,
        n_rows=2,
        z_scale=None,
    ):
        self.G = np.asarray(G, float)
        self.W = np.ones(self.G.shape[0]) if W_diag is None else np.asarray(W_diag, float)
        self.W_inv = 1.0 / self.W
        self.nz = self.G.shape[1]
        nr = int(n_rows)
        self.n_rows = nr
        self.nx = self.nz + nr
        nz = self.nz
        self.z_scale = None if z_scale is None else np.asarray(z_scale, float)
        GtG = (self.G.T * self.W) @ self.G + np.diag(reg_diag)
        if self.z_scale is not None:
            GtG = GtG * np.outer(self.z_scale, self.z_scale)
        P = np.zeros((self.nx, self.nx))
        P[:nz, :nz] = GtG
        P[nz:, nz:] = np.eye(nr) * slack_quad
        P *= 2.0
        self.P = sp.csc_matrix(np.triu(P))
        # linear slack weights: one number for every row, or one per row (priorities, derivation note D27)
        self.q_slack = np.broadcast_to(np.asarray(slack_lin, float), (nr,)).copy()
        self.has_box = z_lo is not None
        self.C_box = None if C_box is None else np.asarray(C_box, float)
        m = 2 * nr + (self.C_box.shape[0] if self.has_box else 0)
        self.m = m
        mask = np.zeros((m, self.nx), bool)
        for j in range(nr):
            mask[j, :nz] = True
            mask[j, nz + j] = True
            mask[nr + j, nz + j] = True
        if self.has_box:
            mask[2 * nr :, :nz] = np.abs(self.C_box) > 0
        rows, cols = np.nonzero(mask)
        A = sp.csc_matrix((np.ones(len(rows)), (rows, cols)), shape=(m, self.nx))
        A.sort_indices()
        self.A = A
        # positions in A.data of the dense CBF-row tau coefficients
        self._pos = np.full((nr, nz), -1, int)
        for c in range(self.nx):
            for k in range(A.indptr[c], A.indptr[c + 1]):
                r = A.indices[k]
                if r < nr and c < nz:
                    self._pos[r, c] = k
        if self.has_box:
            Cfull = np.zeros((m, self.nx))
            Cfull[2 * nr :, :nz] = self.C_box if self.z_scale is None else self.C_box * self.z_scale
            for c in range(self.nx):
                for k in range(A.indptr[c], A.indptr[c + 1]):
                    if A.indices[k] >= 2 * nr:
                        A.data[k] = Cfull[A.indices[k], c]
        self.Ax = A.data.copy()
        self.Ax[self._pos[self._pos >= 0]] = 0.0  # CBF-row coefficients are written every solve
        ng = self.G.shape[0]
        self.g_is_identity = (
            ng <= nz and np.array_equal(self.G[:, :ng], np.eye(ng)) and not np.any(self.G[:, ng:])
        )  # G = [I 0]: a G = [a, 0]
        self._pos_tau = self._pos[
            :, :ng
        ].ravel()  # A.data positions of both rows' tau coefficients (G = [I 0])
        self.l = np.zeros(m)
        self.u = np.full(m, np.inf)
        self.l[nr : 2 * nr] = 0.0
        if self.has_box:
            self.l[2 * nr :] = z_lo
            self.u[2 * nr :] = z_hi
        self.eps_tight = (float(eps_abs), float(eps_rel))
        self.eps_fast = float(eps_fast) if eps_fast is not None else None
        e0 = (self.eps_fast, self.eps_fast) if self.eps_fast is not None else self.eps_tight
        self.settings = dict(
            verbose=False,
            eps_abs=e0[0],
            eps_rel=e0[1],
            max_iter=max_iter,
            polishing=polishing,
            warm_starting=True,
            eps_prim_inf=1e-9,
            eps_dual_inf=1e-9,
            polish_refine_iter=5,
            check_termination=int(check_termination),
        )
        self.n_resolves = 0
        self._qv = np.empty(self.nx)
        self._qv[self.nz :] = self.q_slack
        GtW = self.G.T * self.W if self.z_scale is None else (self.G.T * self.W) * self.z_scale[:, None]
        # -2 G^T W (z_scale) as one C-ordered matrix: q_z = -2 (G^T W tau_des) in one product (the factor -2
        # is exact in floating point, so this equals -2.0 * (GtW @ tau_des) bit for bit)
        self._m2GtW = np.ascontiguousarray(-2.0 * GtW)
        self._slack_upper = (np.inf,) * nr  # the slack upper bounds u[nr:2nr] hold (as floats)
        self._a_scale = None if self.z_scale is None else self.z_scale[:ng].copy()
        self.solver = None
        self.n_setups = 0

    def solve(self, tau_des, a_rows, l_rows, slack_upper=None):
        """a_rows (n_rows, 10) tau-coefficients (normalised), l_rows (n_rows,) lower bounds (-inf: row off);
        slack_upper (n_rows,): upper bounds of the slacks (0: that row is hard in this solve; None: inf).
        Returns x = [z; s] in the original (unscaled) coordinates."""
        nr = self.n_rows
        qv = self._qv
        np.dot(self._m2GtW, tau_des, out=qv[: self.nz])
        if self.g_is_identity:  # only the tau columns change (the rest stay 0)
            if self._a_scale is None:
                self.Ax[self._pos_tau] = a_rows.ravel()
            else:
                self.Ax[self._pos_tau] = (a_rows * self._a_scale).ravel()
        else:
            aG = a_rows @ self.G
            if self.z_scale is not None:
                aG = aG * self.z_scale
            for j in range(nr):
                self.Ax[self._pos[j]] = aG[j]
        self.l[:nr] = l_rows
        # the slack upper bounds as a tuple of floats: compared without numpy (a 2- or 23-entry array_equal
        # costs more than the comparison)
        su_new = (np.inf,) * nr if slack_upper is None else tuple(map(float, slack_upper))
        u_changed = su_new != self._slack_upper
        if u_changed:
            self.u[nr : 2 * nr] = su_new
            self._slack_upper = su_new
        if self.solver is None:
            self.A.data[:] = self.Ax
            self.solver = LeanOSQP()
            self.solver.setup(self.P, qv, self.A, self.l, self.u, **self.settings)
            self.n_setups += 1
        else:
            self.solver.update_q_l_Ax(qv, self.l, self.Ax, self.u if u_changed else None)
        return self.unscaled(self.solver.solve_x_info())

    def unscaled(self, sol: QPSolution) -> QPSolution:
        """The solution with z in the original coordinates (z = z_scale z'); unchanged without scaling."""
        if self.z_scale is None:
            return sol
        x = np.array(sol.x, float)
        x[: self.nz] *= self.z_scale
        return QPSolution(x, sol.info)

    def fast_pass_accepted(self, sol):
        """Fast pass accepted only if solved and polished (polish status 1), or if there is no fast pass."""
        if self.eps_fast is None:
            return True
        return str(sol.info.status) == "solved" and int(sol.info.status_polish) == 1

    def resolve_tight(self):
        """Re-solve the CURRENT data (warm started) at the tight tolerances, then restore the fast ones."""
        self.n_resolves += 1
        self.solver.update_settings(eps_abs=self.eps_tight[0], eps_rel=self.eps_tight[1])
        try:
            return self.unscaled(self.solver.solve_x_info())
        finally:
            self.solver.update_settings(eps_abs=self.eps_fast, eps_rel=self.eps_fast)
