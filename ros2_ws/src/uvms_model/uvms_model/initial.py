"""Initial configuration in compliant contact (paper scenario: f(0) = f0, R_e(0) = R_d)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def _R_to_quat_xyzw(R):
    return pin.Quaternion(R).coeffs().copy()  # Eigen coeffs order: x, y, z, w


def solve_initial_contact(model, contact, f0: float, R_d_IE=None, q_guess=None) -> np.ndarray:
    """Configuration q0 (11,) with the tool tip in the plane at deformation chi0 = Phi^-1(f0), i.e. f(0) = f0,
    and R_IE = R_d_IE exactly.

    The arm joints are kept at q_guess[7:] (default: the nominal mid-range posture of the parameters, for
    which R_BE = I, so R_d = I gives a level vehicle). With the arm fixed, T_IE = T_IB T_BE(q_m) is rigid,
    so the vehicle pose is obtained in closed form (no iteration): R_IB = R_d R_BE^T and
    p_IB = p_e* - R_IB p_BE, where p_e* is the guess tip position projected onto the plane shifted by chi0
    along n_s (tangential coordinates of the guess are kept).
    """
    if R_d_IE is None:
        R_d_IE = np.eye(3)
    R_d_IE = np.asarray(R_d_IE, dtype=float)
    if q_guess is None:
        q_guess = model.neutral()
        q_guess[7:] = model.params.tool.nominal_q_m
    q_guess = np.asarray(q_guess, dtype=float)
    chi0 = contact.inverse_force(f0)
    # T_BE at the fixed arm posture
    qb = model.neutral()
    qb[7:] = q_guess[7:]
    p_BE, R_BE = model.forward_kinematics(qb)
    p_e_guess, _ = model.forward_kinematics(q_guess)
    n = contact.n_s_I
    p_e_star = p_e_guess - n * (n @ (p_e_guess - contact.p_s_I) - chi0)
    R_IB = R_d_IE @ R_BE.T
    q0 = q_guess.copy()
    q0[:3] = p_e_star - R_IB @ p_BE
    q0[3:7] = _R_to_quat_xyzw(R_IB)
    return q0
