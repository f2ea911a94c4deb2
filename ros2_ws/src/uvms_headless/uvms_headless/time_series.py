"""TimeSeries: what one headless closed-loop run recorded (numpy arrays), and its summary."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TimeSeries:
    """Controller-rate samples (100 Hz), kinematic-rate samples (kin_*), plant-rate force (t_phys, f_phys)."""

    t: np.ndarray
    f_true: np.ndarray
    f_meas: np.ndarray
    e: np.ndarray  # controller's errors (measured force)
    e_true: np.ndarray  # true errors (true force)
    e_lo: np.ndarray
    e_hi: np.ndarray
    b_i: np.ndarray  # barriers of the TRUE errors
    b_k: np.ndarray  # soft-min of true scaled barriers
    b_k_ctrl: np.ndarray  # soft-min the controller used
    b_d: np.ndarray
    b_v: np.ndarray
    xi: np.ndarray
    tau: np.ndarray
    tau_des: np.ndarray
    zeta: np.ndarray
    zeta_r: np.ndarray
    zeta_r_dot: np.ndarray
    q: np.ndarray  # (m, 11) the plant configuration at each controller tick
    slack: np.ndarray
    qp_ok: np.ndarray
    qp_status: list
    iterations: np.ndarray
    solve_time_s: np.ndarray  # QP only: OSQP update + solve (+ tight re-solve) + row checks
    step_time_s: np.ndarray  # whole torque step (DynamicCBF.step)
    resolved: np.ndarray  # tight re-solve was needed
    residual: np.ndarray
    kin_residual: np.ndarray
    kin_active: np.ndarray
    degraded: np.ndarray  # DegradedMode value per controller tick (uvms_cbf_control.status)
    uncertified: np.ndarray  # Uncertified flags (int) per controller tick (derivation note D28)
    force_bound: np.ndarray  # N: the torque layer's force-estimate bound per tick (NaN: none, paper)
    t_phys: np.ndarray
    f_phys: np.ndarray
    q0: np.ndarray = field(default_factory=lambda: np.zeros(11))
    # What the statuses of the node graph carry (uvms_headless.report builds the run's RunArrays from them):
    e_ctrl: np.ndarray | None = None  # torque layer's errors res.e (ControllerStatus.e), controller rate
    status: list | None = None  # torque layer's ControlStatus per cycle
    kin_t: np.ndarray | None = None  # kinematic-layer tick times (kinematic_hz), s
    kin_e: np.ndarray | None = None  # KinematicStatus.e (measured force)
    kin_b: np.ndarray | None = None  # KinematicStatus.b
    kin_b_scaled: np.ndarray | None = None  # KinematicStatus.b_scaled
    kin_b_k: np.ndarray | None = None  # KinematicStatus.b_k
    kin_f_used: np.ndarray | None = None  # KinematicStatus.f_measured
    kin_f_d: np.ndarray | None = None  # KinematicStatus.f_desired: f_d(t) the controller used
    kin_status: list | None = None  # kinematic layer's ControlStatus per tick
    kin_uncertified: np.ndarray | None = None  # kinematic layer's Uncertified flags (int) per tick

    def summary(self) -> dict:
        ratio = np.where(self.e_true >= 0, self.e_true / self.e_hi, self.e_true / self.e_lo)  # e_lo = -Mlo
        return dict(
            f_min=float(self.f_phys.min()),
            f_max=float(self.f_phys.max()),
            max_error_ratio=float(np.max(ratio)),
            min_b_i=float(self.b_i.min()),
            min_b_k=float(self.b_k.min()),
            min_b_d=float(np.nanmin(self.b_d)),
            min_b_v=float(np.nanmin(self.b_v)),
            max_abs_xi=float(np.nanmax(np.abs(self.xi))),
            max_slack=float(np.nanmax(self.slack)),
            n_not_ok=int(np.sum(~self.qp_ok)),
            max_residual=float(np.nanmax(self.residual)),
            max_kin_residual=float(np.max(self.kin_residual)),
            solve_time_p50_us=float(np.median(self.solve_time_s) * 1e6),
            solve_time_p99_us=float(np.percentile(self.solve_time_s, 99) * 1e6),
            step_time_p50_us=float(np.median(self.step_time_s) * 1e6),
            step_time_p99_us=float(np.percentile(self.step_time_s, 99) * 1e6),
            n_resolved=int(np.sum(self.resolved)),
        )
