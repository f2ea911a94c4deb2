"""Task errors, their rates and the kinematic barrier functions (pure numpy).

Conventions (docs/core-api.md): every vector name ends with its frame; {I} inertial.

Contact plane: point p_s_I, inward unit normal n_s_I and two unit tangent directions t1_I, t2_I
(n_s, t1, t2 orthonormal). The paper takes n_s = x of {I} and the tangent directions y, z; here
the plane is general and e_y, e_z are the tangential position errors along t1_I, t2_I.

Error vector (paper eq. eq8):  e = [e_f, e_y, e_z, e_o1, e_o2, e_o3]
  e_f = f - f_d                                   # paper eq. err_1
  e_p = T^T (p_e_I - p_d_I),  T = [t1_I t2_I]     # paper eq. err_2 (general plane)
  e_o = 1/2 (n_e x n_d + o_e x o_d + a_e x a_d)   # paper eq. err_4
Rates (paper eq. err_dot, CORRECTED per design.md 3.1):
  e_f_dot = Phi'(chi) n_s^T v_e_I - f_d_dot       # paper eq. err_dot_1
  e_p_dot = T^T v_e_I - p_d_dot                   # paper eq. err_dot_2
  e_o_dot = L^T omega_d_I - L omega_e_I,          # design.md 3.1 (paper eq. err_dot_3 has wrong L/sign)
  L = -1/2 (S(n_d) S(n_e) + S(o_d) S(o_e) + S(a_d) S(a_e))   # design.md 3.1 (paper eq. L_defin is wrong)
"""
from __future__ import annotations

import numpy as np

N_TASK = 6
IDX_F, IDX_Y, IDX_Z = 0, 1, 2
IDX_O = slice(3, 6)


def skew(d):
    """S(d) with S(d) x = d x x (paper Section II)."""
    return np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])


def cross3(a, b):
    """a x b for 3-vectors (np.cross costs ~10 us per call in its generic axis handling)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def orientation_error(R_IE, R_d_IE):
    """e_o = 1/2 sum_k (R_e[:,k] x R_d[:,k])  # paper eq. err_4

    Evaluated as 1/2 vee(Q^T - Q)-style contraction with Q = R_e R_d^T: (sum_k a_k x b_k)_i =
    eps_ijl Q_jl, identical to the column-wise cross products (test_errors_kinematic checks both).
    """
    Q = R_IE @ R_d_IE.T
    return 0.5 * np.array([Q[1, 2] - Q[2, 1], Q[2, 0] - Q[0, 2], Q[0, 1] - Q[1, 0]])


def L_matrix(R_IE, R_d_IE):
    """L = -1/2 (S(n_d)S(n_e) + S(o_d)S(o_e) + S(a_d)S(a_e))  # design.md 3.1 (corrects paper eq. L_defin)

    With S(d)S(e) = e d^T - (d.e) I:  L = 1/2 (tr(Q) I - Q),  Q = R_e R_d^T (same matrix, no loop).
    """
    Q = R_IE @ R_d_IE.T
    L = -0.5 * Q
    tr = 0.5 * (Q[0, 0] + Q[1, 1] + Q[2, 2])
    L[0, 0] += tr
    L[1, 1] += tr
    L[2, 2] += tr
    return L


def L_matrix_reference(R_IE, R_d_IE):
    """Literal sum of skew products (reference for tests)."""
    L = np.zeros((3, 3))
    for k in range(3):
        L += skew(R_d_IE[:, k]) @ skew(R_IE[:, k])
    return -0.5 * L


def orientation_error_reference(R_IE, R_d_IE):
    """Literal column-wise cross products (reference for tests)."""
    return 0.5 * (np.cross(R_IE[:, 0], R_d_IE[:, 0]) + np.cross(R_IE[:, 1], R_d_IE[:, 1])
                  + np.cross(R_IE[:, 2], R_d_IE[:, 2]))


class Plane:
    """Contact plane: p_s_I, inward normal n_s_I, tangents t1_I, t2_I (orthonormalised on construction)."""

    def __init__(self, p_s_I, n_s_I, t1_I=None, t2_I=None):
        self.p_s_I = np.asarray(p_s_I, float).reshape(3)
        n = np.asarray(n_s_I, float).reshape(3)
        nn = np.linalg.norm(n)
        if not np.isfinite(nn) or nn < 1e-12:
            raise ValueError("plane normal n_s_I must be a non-zero finite vector")
        n = n / nn
        if t1_I is None:
            a = np.array([0.0, 1.0, 0.0]) if abs(n[1]) < 0.9 else np.array([0.0, 0.0, 1.0])
            t1 = a - n * (n @ a)
        else:
            t1 = np.asarray(t1_I, float).reshape(3)
            t1 = t1 - n * (n @ t1)
        if np.linalg.norm(t1) < 1e-9:
            raise ValueError("tangent t1_I is parallel to the normal")
        t1 = t1 / np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        if t2_I is not None and np.dot(t2, np.asarray(t2_I, float)) < 0.0:
            t2 = -t2  # keep the user's sign convention for e_z
        self.n_s_I, self.t1_I, self.t2_I = n, t1, t2
        self.T_I = np.column_stack([t1, t2])  # 3x2 tangent basis

    def deformation(self, p_e_I):
        """chi = n_s^T (p_e_I - p_s_I)  # paper eq. deformation (general plane)"""
        return float(self.n_s_I @ (np.asarray(p_e_I) - self.p_s_I))

    def tangential(self, p_I):
        """In-plane coordinates [y, z] of a point, along t1_I, t2_I, relative to p_s_I."""
        return self.T_I.T @ (np.asarray(p_I) - self.p_s_I)

    def point(self, p_t, chi=0.0):
        """Point in {I} with tangential coordinates p_t and depth chi along n_s_I."""
        return self.p_s_I + self.T_I @ np.asarray(p_t) + chi * self.n_s_I


def task_errors(f, p_e_I, R_IE, f_d, p_d_t, R_d_IE, plane: Plane):
    """e (6,)  # paper eq. eq8.  p_d_t: desired in-plane coordinates (2,) along (t1_I, t2_I)."""
    e = np.empty(N_TASK)
    e[IDX_F] = f - f_d                                      # paper eq. err_1
    e[1:3] = plane.tangential(p_e_I) - np.asarray(p_d_t)    # paper eq. err_2 (general plane)
    e[IDX_O] = orientation_error(R_IE, R_d_IE)              # paper eq. err_4
    return e


def error_rate_matrix(R_IE, R_d_IE, plane: Plane, dphi):
    """E (6x6) with e_dot = E @ [v_e_I; omega_e_I] + e_dot_ff, and e_dot_ff (6,) built by error_rate_ff.

    Rows: Phi'(chi) n_s^T  (paper eq. err_dot_1); T^T (paper eq. err_dot_2); -L (design.md 3.1).
    """
    E = np.zeros((6, 6))
    E[IDX_F, :3] = dphi * plane.n_s_I
    E[1:3, :3] = plane.T_I.T
    E[3:6, 3:6] = -L_matrix(R_IE, R_d_IE)
    return E


def error_rate_ff(R_IE, R_d_IE, f_d_dot, p_d_dot_t, omega_d_I):
    """Feed-forward part of e_dot: [-f_d_dot, -p_d_dot, L^T omega_d]  # paper eq. err_dot + design.md 3.1"""
    ff = np.empty(6)
    ff[IDX_F] = -f_d_dot
    ff[1:3] = -np.asarray(p_d_dot_t)
    ff[3:6] = L_matrix(R_IE, R_d_IE).T @ np.asarray(omega_d_I)
    return ff


def task_error_rates(v_e_I, omega_e_I, R_IE, R_d_IE, plane: Plane, dphi, f_d_dot, p_d_dot_t, omega_d_I):
    """e_dot (6,)  # paper eq. err_dot with design.md 3.1"""
    E = error_rate_matrix(R_IE, R_d_IE, plane, dphi)
    return E @ np.concatenate([v_e_I, omega_e_I]) + error_rate_ff(R_IE, R_d_IE, f_d_dot, p_d_dot_t, omega_d_I)


# ---------------------------------------------------------------- barriers
def barriers(e, M_lo, M_hi):
    """b_i = (e_i + Mlo_i)(Mhi_i - e_i)  # paper eq. barrier1"""
    return (e + M_lo) * (M_hi - e)


def barrier_grads(e, M_lo, M_hi):
    """db_i/de_i = Mhi_i - Mlo_i - 2 e_i  # design.md 3.2"""
    return M_hi - M_lo - 2.0 * e


def barrier_scales(M_lo, M_hi):
    """Scale s_i = ((Mlo_i + Mhi_i)/2)^2 = max of b_i, so b_i/s_i in (-inf, 1]  # design.md 3.8"""
    return (0.5 * (np.asarray(M_lo) + np.asarray(M_hi))) ** 2


def soft_min_barrier(e, M_lo, M_hi, eta, scales=None):
    """b_k = -(1/eta) ln sum_i exp(-eta b_i/s_i) and its gradient d b_k / d e (6,).

    # paper eq. under approximation, on SCALED barriers (design.md 3.8: units differ, so scale each
    # b_i by s_i = ((Mlo_i+Mhi_i)/2)^2; a positive scale keeps the safe set). Evaluated with a
    # log-sum-exp shift for numerical stability.
    """
    if scales is None:
        scales = barrier_scales(M_lo, M_hi)
    bs = barriers(e, M_lo, M_hi) / scales
    m = np.min(bs)
    w = np.exp(-eta * (bs - m))
    sw = np.sum(w)
    b_k = m - np.log(sw) / eta
    weights = w / sw                                  # softmax weights, sum to 1
    grad_e = weights * barrier_grads(e, M_lo, M_hi) / scales
    return float(b_k), grad_e
