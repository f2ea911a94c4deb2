"""Error rates and the kinematic barrier functions (pure numpy). The errors e themselves, the contact
plane and the desired quantities are the task's (uvms_scenario.task, paper eq. (8)).

Conventions (docs/core-api.md): every vector name ends with its frame; {I} inertial.

Rates (paper eq. (9), CORRECTED per derivation note D4):
  e_f_dot = Phi'(chi) n_s^T v_e_I - f_d_dot       # paper eq. (9a)
  e_p_dot = T^T v_e_I - p_d_dot                   # paper eq. (9b)
  e_o_dot = L^T omega_d_I - L omega_e_I,          # derivation note D4 (paper eq. (9c) has wrong L/sign)
  L = -1/2 (S(n_d) S(n_e) + S(o_d) S(o_e) + S(a_d) S(a_e))   # derivation note D4 (paper eq. (10) is wrong)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uvms_scenario.task import IDX_F, Plane


def skew(d):
    """S(d) with S(d) x = d x x (paper Section II)."""
    return np.array([[0.0, -d[2], d[1]], [d[2], 0.0, -d[0]], [-d[1], d[0], 0.0]])


def cross3(a, b):
    """a x b for 3-vectors (np.cross costs ~10 us per call in its generic axis handling)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def L_matrix(R_IE, R_d_IE):
    """L = -1/2 (S(n_d)S(n_e) + S(o_d)S(o_e) + S(a_d)S(a_e))  # derivation note D4 (corrects paper eq. (10))

    With S(d)S(e) = e d^T - (d.e) I:  L = 1/2 (tr(Q) I - Q),  Q = R_e R_d^T (same matrix, no loop).
    """
    Q = R_IE @ R_d_IE.T
    L = -0.5 * Q
    q00, _, _, _, q11, _, _, _, q22 = Q.ravel().tolist()
    L.flat[::4] += 0.5 * (q00 + q11 + q22)  # the diagonal, + tr(Q)/2
    return L


def L_condition_number(L) -> float:
    """cond_2(L) of L = L_matrix(R_IE, R_d_IE), in closed form (np.linalg.cond(L) up to rounding).

    Q = R_e R_d^T is a rotation by theta about a unit axis a: Q = c I + s S(a) + (1 - c) a a^T, so
    L = 1/2 ((1 + c) I - s S(a) - (1 - c) a a^T) maps a to c a and the plane normal to a onto itself as a
    scaled rotation of gain sqrt((1 + c)/2) = |cos(theta/2)|: singular values |c| and |cos(theta/2)| (twice),
    with c = cos(theta) = (tr(L) - 1)/2 (tr L = tr Q). inf if one is 0.
    """
    c = 0.5 * (L[0, 0] + L[1, 1] + L[2, 2] - 1.0)
    s_axis, s_plane = abs(c), math.sqrt(max(0.5 * (1.0 + c), 0.0))
    lo, hi = min(s_axis, s_plane), max(s_axis, s_plane)
    return float(hi / lo) if lo > 0.0 else math.inf


def L_matrix_reference(R_IE, R_d_IE):
    """Literal sum of skew products (reference for tests)."""
    L = np.zeros((3, 3))
    for k in range(3):
        L += skew(R_d_IE[:, k]) @ skew(R_IE[:, k])
    return -0.5 * L


def error_rate_matrix(R_IE, R_d_IE, plane: Plane, dphi):
    """E (6x6) with e_dot = E @ [v_e_I; omega_e_I] + e_dot_ff, and e_dot_ff (6,) built by error_rate_ff.

    Rows: Phi'(chi) n_s^T  (paper eq. (9a)); T^T (paper eq. (9b)); -L (derivation note D4).
    """
    E = np.zeros((6, 6))
    E[IDX_F, :3] = dphi * plane.n_s_I
    E[1:3, :3] = plane.T_I.T
    E[3:6, 3:6] = -L_matrix(R_IE, R_d_IE)
    return E


def error_rate_ff(R_IE, R_d_IE, f_d_dot, p_d_dot_t, omega_d_I):
    """Feed-forward part of e_dot: [-f_d_dot, -p_d_dot, L^T omega_d]  # paper eq. (9) + derivation note D4"""
    ff = np.empty(6)
    ff[IDX_F] = -f_d_dot
    ff[1:3] = -np.asarray(p_d_dot_t)
    ff[3:6] = L_matrix(R_IE, R_d_IE).T @ np.asarray(omega_d_I)
    return ff


def task_error_rates(
    v_e_I, omega_e_I, R_IE, R_d_IE, plane: Plane, dphi, f_d_dot, p_d_dot_t, omega_d_I, L=None
):
    """e_dot (6,) = E @ [v_e_I; omega_e_I] + e_dot_ff (error_rate_matrix, error_rate_ff), row block by row
    block  # paper eq. (9) with derivation note D4

    L: L_matrix(R_IE, R_d_IE) if the caller already has it (else computed here)."""
    if L is None:
        L = L_matrix(R_IE, R_d_IE)
    v = np.asarray(v_e_I, dtype=float)
    e_f_dot = dphi * float(plane.n_s_I @ v) - f_d_dot  # paper eq. (9a)
    e_p_dot = plane.T_I.T @ v - np.asarray(p_d_dot_t)  # paper eq. (9b)
    e_o_dot = L.T @ np.asarray(omega_d_I, dtype=float) - L @ np.asarray(omega_e_I, dtype=float)  # D4
    return np.array([e_f_dot, *e_p_dot.tolist(), *e_o_dot.tolist()])


# ---------------------------------------------------------------- barriers
def barriers(e, M_lo, M_hi):
    """b_i = (e_i + Mlo_i)(Mhi_i - e_i)  # paper eq. (15)"""
    return (e + M_lo) * (M_hi - e)


def barrier_grads(e, M_lo, M_hi):
    """db_i/de_i = Mhi_i - Mlo_i - 2 e_i  # derivation note D5"""
    return M_hi - M_lo - 2.0 * e


def barrier_scales(M_lo, M_hi):
    """Scale s_i = ((Mlo_i + Mhi_i)/2)^2 = max of b_i, so b_i/s_i in (-inf, 1]  # derivation note D10"""
    return (0.5 * (np.asarray(M_lo) + np.asarray(M_hi))) ** 2


def soft_min_barrier(e, M_lo, M_hi, eta, scales=None):
    """b_k = -(1/eta) ln sum_i exp(-eta b_i/s_i) and its gradient d b_k / d e (6,).

    # paper eq. (28), on SCALED barriers (derivation note D10: units differ, so scale each
    # b_i by s_i = ((Mlo_i+Mhi_i)/2)^2; a positive scale keeps the safe set). Evaluated with a
    # log-sum-exp shift for numerical stability. (SoftMinBarrier: the same for fixed bounds.)
    """
    return SoftMinBarrier(np.asarray(M_lo, float), np.asarray(M_hi, float), float(eta), scales)(e)


@dataclass(frozen=True, eq=False)
class SoftMinBarrier:
    """soft_min_barrier(e, M_lo, M_hi, eta, scales) for fixed bounds: call with e (6,) -> (b_k, grad_e)."""

    M_lo: np.ndarray
    M_hi: np.ndarray
    eta: float
    scales: np.ndarray | None = None  # None: barrier_scales(M_lo, M_hi)
    _coef: tuple = field(init=False, repr=False)  # (Mlo_i, Mhi_i, s_i) as floats

    def __post_init__(self):
        s = barrier_scales(self.M_lo, self.M_hi) if self.scales is None else self.scales
        object.__setattr__(self, "_coef", tuple(zip(_floats(self.M_lo), _floats(self.M_hi), _floats(s))))

    def __call__(self, e):
        # paper eq. (28) on the scaled barriers (D10); elementwise in plain floats (6 entries: per-call
        # numpy overhead exceeds the arithmetic)
        eta, coef, x = self.eta, self._coef, _floats(e)
        bs = [(xi + lo) * (hi - xi) / s for xi, (lo, hi, s) in zip(x, coef)]  # b_i / s_i, paper eq. (15)
        m = min(bs)
        w = [math.exp(-eta * (b - m)) for b in bs]
        sw = sum(w)
        b_k = m - math.log(sw) / eta
        # softmax weights w_i / sw (sum to 1) times db_i/de_i = Mhi_i - Mlo_i - 2 e_i, over s_i
        grad_e = np.array([wi / sw * (hi - lo - 2.0 * xi) / s for wi, xi, (lo, hi, s) in zip(w, x, coef)])
        return b_k, grad_e

    def tightened(self, eps) -> SoftMinBarrier:
        """The same barrier with every bound moved in by eps (6,) (Mlo_i - eps_i, Mhi_i - eps_i), the scales
        kept: the barrier of an estimate whose error is at most eps keeps the true errors inside the
        original bounds (derivation note D29)."""
        eps = np.asarray(eps, float)
        s = barrier_scales(self.M_lo, self.M_hi) if self.scales is None else self.scales
        return SoftMinBarrier(self.M_lo - eps, self.M_hi - eps, self.eta, s)


def _floats(x) -> list:
    """A 1-D array-like as a list of Python floats."""
    return x.tolist() if isinstance(x, np.ndarray) else [float(v) for v in x]
