"""Kinematic safety layer (paper Section III-B), pure numpy.

Pipeline of KinematicCBF.step(t, q, zeta, f_measured):
  1. e (paper eq. (8)) from measured f, FK and the references.
  2. nominal error rate e_dot_c = -gamma e                      # paper eq. (12)
     (kinematic.nominal_feedforward = false: nominal task velocity without the reference rates, i.e.
     e_dot_c = -gamma e - [f_d_dot, p_d_dot, -L^T omega_d]; used by the ablation variant paper_hard,
     where this nominal lags the reference by ~|p_d_dot|/gamma and the filter alone keeps e bounded)
  3. ZCBFs b_i = (e_i + Mlo_i)(Mhi_i - e_i)                     # paper eq. (15)
     filter: min ||e_dot - e_dot_c||^2 s.t. b_i' e_dot_i >= -a_i b_i  (derivation note D5; replaces the
     paper's Lemma 1 / eqs. (18)-(19), whose printed expression mixes task velocity and errors).
     Separable per coordinate -> exact solution is a one-sided clip (kinematic_filter).
  4. back to the task velocity x_dot_star_I = [v_e_I; omega_e_I]:
       n_s^T v = (e_f_dot + f_d_dot) / Phi_hat'(chi_hat)        # paper eq. (12a), derivation note D5
         Phi_hat' is the ESTIMATE (k_hat) at chi_hat = Phi_hat^-1(f_meas), guarded from below by
         dPhi_lo (derivation note D11: estimate only in this nominal velocity);
       T^T v = e_p_dot + p_d_dot                                  # paper eq. (9b)
       omega = L^-1 (L^T omega_d - e_o_dot)    # derivation note D4 (damped if ill-conditioned)
  5. zeta_r = J^# x_dot_star + (I - J^# J) zeta_0                # paper eq. (20), derivation note D6
     J^# = W^-1 J^T (J W^-1 J^T + mu^2 I)^-1, W = diag(w_vehicle_lin x3, w_vehicle_ang x3, w_arm x4):
     vehicle motion is penalised more than arm motion (defaults 10, 20, 1).
     zeta_0 (secondary tasks): joint-limit avoidance (gradient of sum ((q-q_mid)/range)^2), optional
     numerical manipulability gradient (k_manip, default 0 = off: 4 extra Jacobians per step), vehicle
     roll/pitch levelling (body rates -k_level [roll, pitch, 0]).
     Joint-limit term: -k_jl (q_m - q_mid)/(range/2), i.e. k_jl rad/s at a limit.
     The residual ||J zeta_r - x_dot_star|| is reported every step.
     Hard joint limits (kinematic.joint_limit_cbf, derivation note D25): rows -alpha (q - q_min) <= q_dot
     <= alpha (q_max - q) on the arm rates of zeta_r (joint_limited_resolution).
  6. zeta_r_dot: first-order filtered backward difference of zeta_r over the kinematic step
     (time constant zeta_r_dot_tau; 0 = raw difference). The ROS node and the headless loop call the
     same object, so they produce the same zeta_r_dot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uvms_scenario.reference import Reference
from uvms_scenario.scenario import ContactLaw, Scenario
from uvms_scenario.schema import N_DOF, N_TASK
from uvms_scenario.task import Plane, task_errors

from .certificate import kinematic_certificate, status_flags
from .errors import L_condition_number, L_matrix, SoftMinBarrier, barrier_scales, barriers
from .finite import all_finite
from .force_estimate import ForceEstimator, ForceEvidence
from .linalg import solve
from .status import ControlStatus, Uncertified

ARM_Q = slice(7, 11)  # arm joint angles in q = [p_I (3), quat_IB (4), q_m (4)]
ARM_ZETA = slice(6, N_DOF)  # arm joint rates in zeta = [nu_B (6), qdot_m (4)]


# ---------------------------------------------------------------- contact law estimate
class ContactLawEstimate:
    """Phi_hat(chi) = k_hat chi^p, p = 2 (quadratic), 1.5 (hertz), 1 (linear); inverse and derivative."""

    EXP = {ContactLaw.QUADRATIC: 2.0, ContactLaw.HERTZ: 1.5, ContactLaw.LINEAR: 1.0}

    def __init__(self, law: ContactLaw, k_hat, dphi_lo, dphi_hi):
        self.p = self.EXP[law]
        self.k_hat = float(k_hat)
        self.dphi_lo = float(dphi_lo)
        self.dphi_hi = float(dphi_hi)

    def chi_from_force(self, f):
        """chi_hat = Phi_hat^-1(f) (f clipped at 0)."""
        return (max(f, 0.0) / self.k_hat) ** (1.0 / self.p)

    def dforce(self, chi):
        return self.p * self.k_hat * max(chi, 0.0) ** (self.p - 1.0)

    def dphi_nominal(self, f):
        """Phi_hat'(chi_hat(f)) guarded from below by dPhi_lo (derivation note D5, D11)."""
        return max(self.dforce(self.chi_from_force(f)), self.dphi_lo)


# ---------------------------------------------------------------- closed-form filter
def kinematic_filter(e, e_dot_c, M_lo, M_hi, alpha, f_d_dot=0.0, r_range=(1.0, 1.0)):
    """Exact solution of min ||e_dot - e_dot_c||^2 s.t. b_i'(e_i) e_dot_i >= -a_i b_i  (derivation note D5).

    b_i' > 0: e_dot_i >= -a_i b_i / b_i'  (lower clip)
    b_i' < 0: e_dot_i <= -a_i b_i / b_i'  (upper clip)
    b_i' = 0: row independent of e_dot_i (satisfied iff b_i >= 0; if not, it is infeasible and
              e_dot_c_i is returned and the coordinate flagged active).
    Force row robust over the stiffness (derivation note D22): the commanded normal velocity realises
    the true rate e_f_dot = r e_dot_f + (r - 1) f_d_dot with r = Phi'/Phi_hat' in r_range = [r_lo, r_hi];
    the row b_f' (e_dot_f + f_d_dot (1 - 1/r*)) >= -a_f b_f, r* = r_lo if b_f' f_d_dot > 0 else r_hi,
    makes b_f_dot >= -r a_f b_f hold for every r in the range (r = 1, or f_d_dot = 0: the plain row).
    Returns (e_dot_star, active (6,) bool).
    """
    # per coordinate in plain floats (6 entries: per-call numpy overhead exceeds the arithmetic)
    ex, lo, hi, al = (np.asarray(v, float).tolist() for v in (e, M_lo, M_hi, alpha))
    b = [(x + m_lo) * (m_hi - x) for x, m_lo, m_hi in zip(ex, lo, hi)]  # paper eq. (15)
    db = [m_hi - m_lo - 2.0 * x for x, m_lo, m_hi in zip(ex, lo, hi)]  # derivation note D5
    rhs = [-a * b_i for a, b_i in zip(al, b)]  # alpha_i(b) = a_i b (linear class-K)
    if f_d_dot != 0.0:
        r_worst = r_range[0] if db[0] * f_d_dot > 0.0 else r_range[1]
        rhs[0] += db[0] * f_d_dot * (1.0 / r_worst - 1.0)
    out = np.array(e_dot_c, float).tolist()
    active = [False] * len(out)
    for i in range(len(out)):
        if db[i] > 0.0:
            lim = rhs[i] / db[i]
            if out[i] < lim:
                out[i], active[i] = lim, True
        elif db[i] < 0.0:
            lim = rhs[i] / db[i]
            if out[i] > lim:
                out[i], active[i] = lim, True
        else:
            active[i] = b[i] < 0.0
    return np.array(out), np.array(active)


# ---------------------------------------------------------------- pseudo-inverse
def weighted_damped_pinv(J, w_diag, mu2):
    """J^# = W^-1 J^T (J W^-1 J^T + mu^2 I)^-1  (derivation note D6)."""
    Wi = 1.0 / np.asarray(w_diag)
    JWi = J * Wi  # J W^-1
    A = JWi @ J.T
    A.flat[:: A.shape[0] + 1] += mu2  # the diagonal
    return solve(A, JWi).T  # (W^-1 J^T A^-1), A symmetric


def redundancy_resolution(J, w_diag, mu2, x_dot, zeta_0):
    """zeta_r = J^# x_dot + (I - J^# J) zeta_0 = zeta_0 + J^# (x_dot - J zeta_0)  # paper eq. (20), D6

    J^# as in weighted_damped_pinv, applied to one vector (one solve, J^# itself is not formed)."""
    JWi = J * (1.0 / np.asarray(w_diag))  # J W^-1
    A = JWi @ J.T
    A.flat[:: A.shape[0] + 1] += mu2  # the diagonal
    return zeta_0 + JWi.T @ solve(A, x_dot - J @ zeta_0)


def joint_limit_bounds(q_m, q_min, q_max, alpha):
    """(lo, hi) of the arm joint rates from the ZCBFs b = q - q_min >= 0 and b = q_max - q >= 0 with
    b_dot >= -alpha b: -alpha (q - q_min) <= q_dot <= alpha (q_max - q)  # derivation note D25"""
    return -alpha * (q_m - q_min), alpha * (q_max - q_m)


def joint_limited_resolution(J, w_diag, mu2, x_dot, zeta_0, lo, hi):
    """eq. (20) with the arm rates kept in [lo, hi] (derivation note D25): a joint whose rate leaves its
    interval is fixed at the bound and the task is resolved again over the other DOFs (at most once per
    joint); a final clip makes the bounds exact. Returns (zeta_r, limited (4,) bool)."""
    zeta_r = redundancy_resolution(J, w_diag, mu2, x_dot, zeta_0)
    limited = np.zeros(N_DOF - ARM_ZETA.start, bool)
    rates = zeta_r[ARM_ZETA].tolist()
    if all(a <= r <= b for r, a, b in zip(rates, lo.tolist(), hi.tolist())):
        return zeta_r, limited  # every arm rate within its bounds (the common case): nothing to fix or clip
    for _ in range(len(limited)):
        qd = zeta_r[ARM_ZETA]
        out = ((qd < lo) | (qd > hi)) & ~limited
        if not out.any():
            break
        limited |= out
        fixed = np.zeros(N_DOF, bool)
        fixed[ARM_ZETA] = limited
        values = np.zeros(N_DOF)
        values[ARM_ZETA] = np.where(limited, np.clip(qd, lo, hi), 0.0)
        free = ~fixed
        zeta_r = values
        zeta_r[free] = redundancy_resolution(
            J[:, free], w_diag[free], mu2, x_dot - J[:, fixed] @ values[fixed], zeta_0[free]
        )
    zeta_r[ARM_ZETA] = np.clip(zeta_r[ARM_ZETA], lo, hi)
    return zeta_r, limited


def quat_xyzw_to_rpy(qx, qy, qz, qw):
    roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    s = max(-1.0, min(1.0, 2 * (qw * qy - qz * qx)))
    pitch = math.asin(s)
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return roll, pitch, yaw


@dataclass
class KinematicOutput:
    t: float
    zeta_r: np.ndarray  # (10,)
    zeta_r_dot: np.ndarray  # (10,)
    x_dot_star_I: np.ndarray  # (6,) [v_e_I; omega_e_I]
    e: np.ndarray  # (6,)
    e_lo: np.ndarray  # (6,) = -Mlo
    e_hi: np.ndarray  # (6,) = Mhi
    b: np.ndarray  # (6,) paper eq. (15)
    active: np.ndarray  # (6,) bool: CBF clip active
    e_dot_c: np.ndarray  # (6,) nominal
    e_dot_star: np.ndarray  # (6,) filtered
    residual: float  # ||J zeta_r - x_dot_star||
    f_used: float  # (filtered) measured force used for e_f
    dphi_hat: float  # Phi_hat'(chi_hat) (guarded)
    L_cond: float
    f_d: float  # desired force at t, N
    b_scaled: np.ndarray  # (6,) b_i / ((Mlo_i + Mhi_i)/2)^2 (derivation note D10)
    chi_hat: float  # Phi_hat^-1(f_used), m
    b_k: float  # soft-min of the scaled barriers (eta of the energy row), as the torque layer sees it
    status: ControlStatus = ControlStatus.OK
    joint_limited: np.ndarray | None = None  # (4,) bool: the joint-limit row bounds this arm rate (D25)
    uncertified: Uncertified = Uncertified(0)  # the cycle's certificate (derivation note D28)
    force_bound: float = math.nan  # N: the force estimate's stated bound (robust, D29), NaN otherwise

    @property
    def ok(self) -> bool:
        return self.status is ControlStatus.OK


class KinematicCBF:
    """One object per controller; the node and the headless loop call it through ControllerCore."""

    def __init__(
        self,
        scenario: Scenario,
        model,
        plane: Plane,
        reference: Reference,
        dphi_bounds: tuple[float, float],
        cbf_enabled: bool | None = None,
        force_estimate=None,
        robust_profile: bool | None = None,
    ):
        self.model = model
        # the robust profile: the force estimate with a stated bound (derivation note D29), else None
        self.force_estimator = None if force_estimate is None else ForceEstimator(force_estimate)
        # the certificate is the robust profile's (also with the force estimate ablated: raw force, eps = 0)
        self.robust = force_estimate is not None if robust_profile is None else bool(robust_profile)
        self.plane = plane
        self.reference = reference
        self.M_lo, self.M_hi = scenario.M_lo, scenario.M_hi
        self.eta = float(scenario.dynamic.energy_cbf.eta)
        self.scales = barrier_scales(self.M_lo, self.M_hi)
        self.soft_min = SoftMinBarrier(self.M_lo, self.M_hi, self.eta, self.scales)
        k = scenario.kinematic
        c = scenario.contact
        self.cbf_enabled = k.cbf_enabled if cbf_enabled is None else bool(cbf_enabled)
        self.gamma = float(k.gamma)
        self.feedforward = bool(k.nominal_feedforward)
        self.alpha = np.array(k.alpha, float)
        self.law = ContactLawEstimate(c.law, c.k_hat, dphi_bounds[0], dphi_bounds[1])
        self.robust_force = bool(k.robust_force_channel)
        self.w_diag = np.array([k.w_vehicle_lin] * 3 + [k.w_vehicle_ang] * 3 + [k.w_arm] * 4, float)
        self.mu2 = float(k.damping)
        self.k_jl, self.k_manip, self.k_level = k.k_joint_limit, k.k_manip, k.k_level
        self.q_min = np.array(k.joint_min, float)
        self.q_max = np.array(k.joint_max, float)
        self.jl_on = bool(k.joint_limit_cbf.enabled)
        self.jl_alpha = float(k.joint_limit_cbf.alpha)
        # joint-limit task constants (zeta_0): mid point and half range per joint
        self._q_mid_half = tuple(
            zip((0.5 * (self.q_max + self.q_min)).tolist(), (0.5 * (self.q_max - self.q_min)).tolist())
        )
        self._e_lo = -self.M_lo  # shared by the outputs (read-only)
        self._e_lo.setflags(write=False)
        self.tau_zr = float(k.zeta_r_dot_tau)
        self.tau_f = float(k.force_filter_tau)
        self.L_cond_max = float(k.L_cond_max)
        self.reset()

    def reset(self):
        self.t_prev = None
        self.zr_prev = None
        self.zr_dot = np.zeros(N_DOF)
        self.f_filt = None
        self.last = None
        if self.force_estimator is not None:
            self.force_estimator.reset()

    # -- secondary tasks
    def zeta_0(self, q):
        z0 = [0.0] * N_DOF  # plain floats, one array at the end (10 entries)
        if self.k_jl > 0:
            # gradient of H = 1/2 sum ((q - q_mid)/(range/2))^2, scaled so k_jl is the rate (rad/s) at a limit
            for j, (qj, (mid, half)) in enumerate(zip(q[ARM_Q].tolist(), self._q_mid_half)):
                z0[ARM_ZETA.start + j] += -self.k_jl * (qj - mid) / half
        if self.k_level > 0:
            roll, pitch, _ = quat_xyzw_to_rpy(*q[3:7].tolist())
            z0[3] += -self.k_level * roll
            z0[4] += -self.k_level * pitch
        z0 = np.array(z0)
        if self.k_manip > 0:

            def manip(qq):
                Jm = self.model.jacobian(qq)
                return math.sqrt(max(np.linalg.det(Jm @ Jm.T), 0.0))

            h = 1e-5
            w0 = manip(q)
            for j in range(4):
                qq = q.copy()
                qq[7 + j] += h
                z0[6 + j] += self.k_manip * (manip(qq) - w0) / h
        return z0

    def step(self, t, q, zeta, f_measured) -> KinematicOutput:
        q = np.asarray(q, float)
        if not (all_finite(q) and math.isfinite(f_measured) and math.isfinite(t)):
            return self.hold(t, ControlStatus.NONFINITE_INPUT)
        p_e_I, R_IE, J = self.model.tool_pose_and_jacobian(q)
        M_lo, M_hi, soft_min, est = self.M_lo, self.M_hi, self.soft_min, None
        if self.force_estimator is not None:  # the estimate with its stated bound (derivation note D29)
            n = self.plane.n_s_I
            dt = 0.0 if self.t_prev is None else max(t - self.t_prev, 0.0)
            chi = float(n @ (p_e_I - self.plane.p_s_I))
            v_n = float(n @ (J[:3] @ np.asarray(zeta, float)))
            est = self.force_estimator.update(float(f_measured), chi, v_n, dt)
            f = est.f_hat
            tighten = np.zeros(N_TASK)
            tighten[0] = est.eps
            M_lo, M_hi, soft_min = M_lo - tighten, M_hi - tighten, self.soft_min.tightened(tighten)
        elif self.f_filt is None or self.tau_f <= 0.0 or self.t_prev is None:
            f = float(f_measured)  # force (optional first-order filter of the noisy measurement)
        else:
            dt = max(t - self.t_prev, 0.0)
            f = self.f_filt + dt / (self.tau_f + dt) * (float(f_measured) - self.f_filt)
        self.f_filt = f

        f_d, f_d_dot, p_d_t, p_d_dot_t, R_d_IE, omega_d_I = self.reference.at(t)
        e = task_errors(f, p_e_I, R_IE, f_d, p_d_t, R_d_IE, self.plane)  # paper eq. (8)
        b = barriers(e, M_lo, M_hi)  # paper eq. (15), bounds tightened by the force bound (D29)
        e_dot_c = -self.gamma * e  # paper eq. (12)
        L = L_matrix(R_IE, R_d_IE)  # derivation note D4
        if not self.feedforward:
            # nominal task velocity WITHOUT the reference rates (pure regulator): v_n = -gamma e_f / Phi',
            # v_t = -gamma e_p, omega = gamma L^-1 e_o; its error rate is
            # e_dot_c = -gamma e - [f_d_dot, p_d_dot, -L^T omega_d]   (eq. (9) with these velocities)
            e_dot_c = e_dot_c - np.concatenate([[f_d_dot], p_d_dot_t, -(L.T @ omega_d_I)])
        dphi_hat = self.law.dphi_nominal(f)  # derivation note D11
        if self.cbf_enabled:
            r_range = (
                (self.law.dphi_lo / dphi_hat, self.law.dphi_hi / dphi_hat)
                if self.robust_force
                else (1.0, 1.0)
            )
            e_dot_star, active = kinematic_filter(
                e, e_dot_c, M_lo, M_hi, self.alpha, f_d_dot, r_range
            )  # derivation note D5, D22 (D29: bounds tightened by the force bound)
        else:
            e_dot_star, active = e_dot_c.copy(), np.zeros(6, bool)

        # back to task velocity
        pl = self.plane
        v_e_I = pl.n_s_I * ((e_dot_star[0] + f_d_dot) / dphi_hat) + pl.T_I @ (e_dot_star[1:3] + p_d_dot_t)
        rhs = L.T @ omega_d_I - e_dot_star[3:6]
        Lc = L_condition_number(L)
        if Lc < self.L_cond_max:
            omega_e_I = solve(L, rhs)
        else:  # guard near singular L (|relative rotation| -> 90 deg): damped least squares
            omega_e_I = solve(L.T @ L + 1e-3 * np.eye(3), L.T @ rhs)
        x_dot_star_I = np.concatenate([v_e_I, omega_e_I])

        # redundancy resolution  # paper eq. (20), derivation note D6
        if self.jl_on:
            lo, hi = joint_limit_bounds(q[ARM_Q], self.q_min, self.q_max, self.jl_alpha)
            zeta_r, joint_limited = joint_limited_resolution(
                J, self.w_diag, self.mu2, x_dot_star_I, self.zeta_0(q), lo, hi
            )
        else:
            zeta_r = redundancy_resolution(J, self.w_diag, self.mu2, x_dot_star_I, self.zeta_0(q))
            joint_limited = np.zeros(N_DOF - ARM_ZETA.start, bool)
        r = J @ zeta_r - x_dot_star_I
        residual = math.sqrt(r @ r)  # = np.linalg.norm(r)

        # zeta_r_dot: filtered backward difference over the kinematic step
        if self.zr_prev is not None and t > self.t_prev:
            dt = t - self.t_prev
            raw = (zeta_r - self.zr_prev) / dt
            a = 1.0 if self.tau_zr <= 0 else dt / (self.tau_zr + dt)
            self.zr_dot = self.zr_dot + a * (raw - self.zr_dot)
        self.zr_prev, self.t_prev = zeta_r.copy(), t
        b_k, _ = soft_min(e)  # paper eq. (28), derivation note D10
        uncertified = kinematic_certificate(  # the filter switched off (an ablation): NOT_ROBUST
            ControlStatus.OK,
            self.robust and self.cbf_enabled,
            est.evidence if est is not None else ForceEvidence.CONSISTENT,
            float(np.min(b)),
        )
        out = KinematicOutput(
            t=float(t),
            zeta_r=zeta_r,
            zeta_r_dot=self.zr_dot.copy(),
            x_dot_star_I=x_dot_star_I,
            e=e,
            e_lo=self._e_lo,
            e_hi=self.M_hi,
            b=b,
            active=active,
            e_dot_c=e_dot_c,
            e_dot_star=e_dot_star,
            residual=residual,
            f_used=f,
            dphi_hat=dphi_hat,
            L_cond=float(Lc),
            f_d=float(f_d),
            b_scaled=b / self.scales,
            chi_hat=float(self.law.chi_from_force(max(f, 0.0))),
            b_k=b_k,
            joint_limited=joint_limited,
            uncertified=uncertified,
            force_bound=est.eps if est is not None else math.nan,
        )
        self.last = out
        return out

    def hold(self, t, status: ControlStatus) -> KinematicOutput:
        """Inputs unusable: keep the previous reference (or zero before the first), flagged; never raises."""
        o = self.last
        if o is not None:
            return KinematicOutput(
                t=float(t) if np.isfinite(t) else o.t,
                zeta_r=o.zeta_r.copy(),
                zeta_r_dot=np.zeros(N_DOF),
                x_dot_star_I=o.x_dot_star_I.copy(),
                e=o.e.copy(),
                e_lo=o.e_lo,
                e_hi=o.e_hi,
                b=o.b.copy(),
                active=o.active.copy(),
                e_dot_c=o.e_dot_c,
                e_dot_star=o.e_dot_star,
                residual=o.residual,
                f_used=o.f_used,
                dphi_hat=o.dphi_hat,
                L_cond=o.L_cond,
                f_d=o.f_d,
                b_scaled=o.b_scaled.copy(),
                chi_hat=o.chi_hat,
                b_k=o.b_k,
                status=status,
                uncertified=self.held_flags(status),
            )
        z = np.zeros(N_TASK)
        return KinematicOutput(
            t=0.0,
            zeta_r=np.zeros(N_DOF),
            zeta_r_dot=np.zeros(N_DOF),
            x_dot_star_I=z,
            e=z.copy(),
            e_lo=-self.M_lo,
            e_hi=self.M_hi,
            b=z.copy(),
            active=np.zeros(6, bool),
            e_dot_c=z,
            e_dot_star=z,
            residual=0.0,
            f_used=0.0,
            dphi_hat=0.0,
            L_cond=0.0,
            f_d=float(self.reference.at(0.0).f_d),
            b_scaled=z.copy(),
            chi_hat=0.0,
            b_k=0.0,
            status=status,
            uncertified=self.held_flags(status),
        )

    def held_flags(self, status: ControlStatus) -> Uncertified:
        """The certificate of a held cycle: its status's flags (and NOT_ROBUST for the paper profile)."""
        return status_flags(status) | (Uncertified(0) if self.robust else Uncertified.NOT_ROBUST)
