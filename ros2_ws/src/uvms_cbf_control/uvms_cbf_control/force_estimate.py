"""Estimate of the normal contact force with a stated error bound (derivation note D29), pure floats.

A complementary filter: each tick the last estimate is moved by the force's rate seen through the
kinematics, then corrected by the F/T measurement,
    f_pred = f_hat + dt phi_c v_n,              f_hat <- f_pred + a (f_m - f_pred),
with v_n = n_s . v_e_I the tool's normal velocity (kinematics), phi_c the centre of [dphi_lo, dphi_hi]
(Phi' on the safe set for k in k_range, derivation note D11) and a in (0, 1] the filter gain. Its error
e = f - f_hat obeys e_k = (1 - a)(e_{k-1} + w_k) - a n_k with the model residual w_k (the stiffness's
spread |Phi' - phi_c| <= dphi_w = (dphi_hi - dphi_lo)/2 times v_n, and v_n changing within the period)
and the measurement noise n_k (zero mean, standard deviation sigma, independent). So
    |e_k| <= D_k + n_sigma sqrt(V_k),   D_k = (1 - a)(D_{k-1} + dt (dphi_w |v_n| + dphi_hi |dv_n|)),
                                         V_k = (1 - a)^2 V_{k-1} + a^2 sigma^2,
the deterministic part exactly, the noise part as n_sigma standard deviations (Gaussian: P = 5.7e-7 per
sample at 5 sigma). The first sample is fused with the contact law seen through the kinematics,
f in [k_lo chi^p, k_hi chi^p] (chi the deformation, paper eqs. (2), (4)): the estimate starts at the
middle of that interval's intersection with [f_m - n_sigma sigma, f_m + n_sigma sigma] with D_0 its
half-width and V_0 = 0.

Every tick the filter's interval [f_hat - eps, f_hat + eps] is intersected with the contact law's
[k_lo chi^p, k_hi chi^p] (the estimate is the intersection's middle, its bound the half-width; the filter
itself runs on). Every tick the evidence is checked against the stated assumptions:
  * the innovation f_m - f_pred within n_sigma sqrt(sigma^2 + V) + D (else MEASUREMENT_INCONSISTENT:
    noise beyond its bound, a sensor fault, or a rate the stiffness bounds do not allow);
  * the two intervals meeting (else STIFFNESS_INCONSISTENT: the wall is not as stiff as k_range says, and
    the estimate is the filter's alone).
A barrier of e_f = f - f_d evaluated on f_hat with its bounds tightened by eps keeps the true e_f inside
its bounds (derivation note D29).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass


class ForceEvidence(enum.IntEnum):
    """What the tick's evidence said about the stated assumptions."""

    CONSISTENT = 0
    MEASUREMENT_INCONSISTENT = 1
    STIFFNESS_INCONSISTENT = 2


@dataclass(frozen=True)
class ForceEstimate:
    f_hat: float  # N: the middle of the filter's and the contact law's intervals
    eps: float  # N: |f - f_hat| <= eps while the assumptions hold
    evidence: ForceEvidence
    f_filtered: float  # N: the filter's own estimate (its error changes smoothly: change_bound)
    filter_bound: float  # N: |f - f_filtered| <= filter_bound
    change_bound: float  # N: bound of |e_next - e_now| of the filter's error e = f - f_filtered


@dataclass(frozen=True)
class ForceEstimatorConfig:
    noise_std: float  # sigma, N: the design standard deviation of the normal-force measurement noise
    n_sigma: float  # the noise part of the bound in standard deviations
    gain: float  # a in (0, 1]
    law_exponent: float  # p of Phi(chi) = k chi^p
    k_lo: float
    k_hi: float
    dphi_lo: float  # N/m
    dphi_hi: float  # N/m

    @property
    def steady_noise_bound(self) -> float:
        """n_sigma x the steady standard deviation of the filtered noise, sigma sqrt(a / (2 - a))."""
        a = self.gain
        return self.n_sigma * self.noise_std * math.sqrt(a / (2.0 - a))


class ForceEstimator:
    """update(f_measured, chi, v_n, dt) -> ForceEstimate, once per control tick (dt = 0 at the first)."""

    def __init__(self, config: ForceEstimatorConfig):
        if not 0.0 < config.gain <= 1.0:
            raise ValueError(f"force estimate gain must be in (0, 1], got {config.gain}")
        self.cfg = config
        self.phi_c = 0.5 * (config.dphi_lo + config.dphi_hi)
        self.dphi_w = 0.5 * (config.dphi_hi - config.dphi_lo)
        self.reset()

    def reset(self):
        self.f_hat = None
        self.D = 0.0
        self.V = 0.0
        self.v_prev = 0.0

    def kinematic_interval(self, chi: float) -> tuple[float, float]:
        """[k_lo chi^p, k_hi chi^p] for chi > 0, else [0, 0]."""
        if chi <= 0.0:
            return 0.0, 0.0
        c = chi**self.cfg.law_exponent
        return self.cfg.k_lo * c, self.cfg.k_hi * c

    def bound(self) -> float:
        return self.D + self.cfg.n_sigma * math.sqrt(self.V)

    def change_bound(self, w: float) -> float:
        """Bound of one tick's change of the filter's error, e_{k+1} - e_k = -a (e_k + w) + w - a n (the
        recursion of the module docstring): a (bound + n_sigma sigma) + w, with w the next residual bound,
        taken as twice this tick's (v_n changes by little within two periods) plus 1e-9 N."""
        c = self.cfg
        return c.gain * (self.bound() + c.n_sigma * c.noise_std) + 2.0 * w + 1e-9

    def estimate(self, evidence, k_lo, k_hi, w) -> ForceEstimate:
        """The tick's ForceEstimate: the filter's interval met with the contact law's [k_lo, k_hi]."""
        eps = self.bound()
        change = self.change_bound(w)
        lo, hi = max(self.f_hat - eps, k_lo), min(self.f_hat + eps, k_hi)
        if lo > hi:  # the filter's interval and the contact law's do not meet
            if evidence is ForceEvidence.CONSISTENT:
                evidence = ForceEvidence.STIFFNESS_INCONSISTENT
            return ForceEstimate(self.f_hat, eps, evidence, self.f_hat, eps, change)
        # both intervals hold the true force under their assumptions: the estimate is their intersection
        return ForceEstimate(0.5 * (lo + hi), 0.5 * (hi - lo), evidence, self.f_hat, eps, change)

    def update(self, f_measured: float, chi: float, v_n: float, dt: float) -> ForceEstimate:
        c = self.cfg
        k_lo, k_hi = self.kinematic_interval(chi)
        n_bar = c.n_sigma * c.noise_std
        if self.f_hat is None or not dt > 0.0:  # the first sample, fused with the kinematics
            lo, hi = max(f_measured - n_bar, k_lo), min(f_measured + n_bar, k_hi)
            evidence = ForceEvidence.CONSISTENT
            if lo > hi:
                lo, hi = f_measured - n_bar, f_measured + n_bar
                evidence = ForceEvidence.STIFFNESS_INCONSISTENT
            self.f_hat, self.D, self.V, self.v_prev = 0.5 * (lo + hi), 0.5 * (hi - lo), 0.0, v_n
            return self.estimate(evidence, k_lo, k_hi, 0.0)
        a = c.gain
        f_pred = self.f_hat + dt * self.phi_c * v_n
        w = dt * (self.dphi_w * abs(v_n) + c.dphi_hi * abs(v_n - self.v_prev))  # the residual's bound
        D_pred = self.D + w
        innovation = f_measured - f_pred
        evidence = ForceEvidence.CONSISTENT
        if abs(innovation) > c.n_sigma * math.sqrt(c.noise_std**2 + self.V) + D_pred:
            evidence = ForceEvidence.MEASUREMENT_INCONSISTENT
        self.f_hat = f_pred + a * innovation
        self.D = (1.0 - a) * D_pred
        self.V = (1.0 - a) ** 2 * self.V + (a * c.noise_std) ** 2
        self.v_prev = v_n
        return self.estimate(evidence, k_lo, k_hi, w)
