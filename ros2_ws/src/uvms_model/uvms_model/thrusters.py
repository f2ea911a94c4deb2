"""Thruster allocation for the 8-thruster BlueROV2 Heavy (von Benzon 2022 geometry).

B (6,8): column i = [d_i; r_i x d_i]; wrench_B = B thrust. Limits per thruster [f_min, f_max] (T200, 16 V).
allocate(): regularised box-constrained least squares
    min ||B u - w||^2 + eps ||u||^2  s.t.  f_min <= u <= f_max
(eps = 1e-12 makes the feasible case the minimum-norm exact solution), solved by a
small bounded-variable active-set method (Lawson-Hanson BVLS style). saturated = the requested wrench is
not achievable within limits (residual > 1e-6 (1 + |w|)).
"""

from __future__ import annotations

import numpy as np


class ThrusterAllocation:
    def __init__(self, params, eps: float = 1e-12):
        tp = params.thrusters
        r, d = tp.positions_B, tp.directions_B
        self.B = np.vstack([d.T, np.cross(r, d).T])  # (6,8)
        self.f_min = np.full(8, tp.f_min)
        self.f_max = np.full(8, tp.f_max)
        self.eps = eps
        self._A = np.vstack([self.B, np.sqrt(eps) * np.eye(8)])
        self._pinv = np.linalg.pinv(self.B)

    def _solve_free(self, w, u, free):
        """LS on free variables with the others fixed at u."""
        A = self._A
        b = np.concatenate([w, np.zeros(8)])
        fixed = ~free
        rhs = b - A[:, fixed] @ u[fixed]
        sol, *_ = np.linalg.lstsq(A[:, free], rhs, rcond=None)
        out = u.copy()
        out[free] = sol
        return out

    def allocate(self, wrench_B):
        """wrench_B (6,) [F N; M N m] -> (thrust (8,) N, wrench_achieved_B (6,), saturated bool)."""
        w = np.asarray(wrench_B, dtype=float).reshape(6)
        lo, hi = self.f_min, self.f_max
        u = self._pinv @ w
        if np.all(u >= lo) and np.all(u <= hi):
            return u, self.B @ u, False
        A = self._A
        b = np.concatenate([w, np.zeros(8)])
        u = np.clip(u, lo, hi)
        at_lo = u <= lo
        at_hi = u >= hi
        for _ in range(100):
            free = ~(at_lo | at_hi)
            grad = A.T @ (A @ u - b)
            # KKT for bound variables: at lower need grad >= 0, at upper need grad <= 0
            viol = np.where(at_lo, -grad, 0.0) + np.where(at_hi, grad, 0.0)
            if free.any():
                z = self._solve_free(w, u, free)
                if np.all(z[free] >= lo[free] - 1e-12) and np.all(z[free] <= hi[free] + 1e-12):
                    u = np.clip(z, lo, hi)
                    grad = A.T @ (A @ u - b)
                    viol = np.where(at_lo, -grad, 0.0) + np.where(at_hi, grad, 0.0)
                    if viol.max(initial=0.0) <= 1e-10:
                        break
                    i = int(np.argmax(viol))
                    at_lo[i] = at_hi[i] = False
                    continue
                # step toward z until a bound is hit
                dz = z - u
                alpha = 1.0
                for i in np.flatnonzero(free):
                    if dz[i] > 0 and u[i] + dz[i] > hi[i]:
                        alpha = min(alpha, (hi[i] - u[i]) / dz[i])
                    elif dz[i] < 0 and u[i] + dz[i] < lo[i]:
                        alpha = min(alpha, (lo[i] - u[i]) / dz[i])
                u = np.clip(u + alpha * dz, lo, hi)
                at_lo |= free & (u <= lo + 1e-12)
                at_hi |= free & (u >= hi - 1e-12)
            else:
                if viol.max(initial=0.0) <= 1e-10:
                    break
                i = int(np.argmax(viol))
                at_lo[i] = at_hi[i] = False
        ach = self.B @ u
        sat = bool(np.linalg.norm(ach - w) > 1e-6 * (1.0 + np.linalg.norm(w)))
        return u, ach, sat
