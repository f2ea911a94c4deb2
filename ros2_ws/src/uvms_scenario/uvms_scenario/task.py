"""The task of the paper: contact plane, desired quantities and the task errors e (paper eq. (8)).

Pure numpy. Shared by the controller (which drives e), the scenario assembly (which checks e(0)) and
the analysis (which judges e against its bounds), so that every side means the same e.

Contact plane: point p_s_I, inward unit normal n_s_I and two unit tangent directions t1_I, t2_I
(n_s, t1, t2 orthonormal). The paper takes n_s = x of {I} and the tangent directions y, z; here
the plane is general and e_y, e_z are the tangential position errors along t1_I, t2_I.

Error vector (paper eq. (8)):  e = [e_f, e_y, e_z, e_o1, e_o2, e_o3]
  e_f = f - f_d                                   # paper eq. (8a)
  e_p = T^T (p_e_I - p_d_I),  T = [t1_I t2_I]     # paper eq. (8b) (general plane)
  e_o = 1/2 (n_e x n_d + o_e x o_d + a_e x a_d)   # paper eq. (8c)
"""

from __future__ import annotations

import numpy as np

N_TASK = 6
IDX_F = 0
ERROR_NAMES = ("f", "y", "z", "o1", "o2", "o3")


def orientation_error(R_IE, R_d_IE):
    """e_o = 1/2 sum_k (R_e[:,k] x R_d[:,k])  # paper eq. (8c)

    Evaluated as 1/2 vee(Q^T - Q)-style contraction with Q = R_e R_d^T: (sum_k a_k x b_k)_i =
    eps_ijl Q_jl, identical to the column-wise cross products (test_errors_kinematic checks both).
    """
    return np.array(_orientation_error3(R_IE, R_d_IE))


def _orientation_error3(R_IE, R_d_IE):
    """orientation_error as 3 floats (hot path: no small-array numpy calls)."""
    _, q01, q02, q10, _, q12, q20, q21, _ = (R_IE @ R_d_IE.T).ravel().tolist()  # Q = R_e R_d^T
    return 0.5 * (q12 - q21), 0.5 * (q20 - q02), 0.5 * (q01 - q10)


def orientation_error_reference(R_IE, R_d_IE):
    """Literal column-wise cross products (reference for tests)."""
    return 0.5 * (
        np.cross(R_IE[:, 0], R_d_IE[:, 0])
        + np.cross(R_IE[:, 1], R_d_IE[:, 1])
        + np.cross(R_IE[:, 2], R_d_IE[:, 2])
    )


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
        """chi = n_s^T (p_e_I - p_s_I)  # paper eq. (2) (general plane)"""
        return float(self.n_s_I @ (np.asarray(p_e_I) - self.p_s_I))

    def tangential(self, p_I):
        """In-plane coordinates [y, z] of a point, along t1_I, t2_I, relative to p_s_I."""
        return self.T_I.T @ (np.asarray(p_I) - self.p_s_I)

    def point(self, p_t, chi=0.0):
        """Point in {I} with tangential coordinates p_t and depth chi along n_s_I."""
        return self.p_s_I + self.T_I @ np.asarray(p_t) + chi * self.n_s_I


def task_errors(f, p_e_I, R_IE, f_d, p_d_t, R_d_IE, plane: Plane):
    """e (6,)  # paper eq. (8).  p_d_t: desired in-plane coordinates (2,) along (t1_I, t2_I)."""
    e_f = f - f_d  # paper eq. (8a)
    (y, z), (y_d, z_d) = plane.tangential(p_e_I).tolist(), _floats2(p_d_t)
    e_p = (y - y_d, z - z_d)  # paper eq. (8b) (general plane)
    e_o = _orientation_error3(R_IE, R_d_IE)  # paper eq. (8c)
    return np.array((e_f, *e_p, *e_o))


def _floats2(v):
    """A 2-vector as 2 Python floats."""
    return v.tolist() if isinstance(v, np.ndarray) else (float(v[0]), float(v[1]))
