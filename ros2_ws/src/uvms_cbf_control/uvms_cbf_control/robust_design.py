"""The robust profile's design values, built once from a scenario's assembly: the force estimate's
configuration (derivation note D29) and the disturbance set the rows assume (derivation note D30)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uvms_scenario.assembly import Assembly, current_peak
from uvms_scenario.design_envelope import disturbance_increment, initial_disturbance_set

from .force_estimate import ForceEstimatorConfig
from .kinematic_cbf import ContactLawEstimate
from .period_disturbance import DisturbanceDesign

N_SIGMA = 5.0  # the noise parts of the stated bounds, in standard deviations (Gaussian: 5.7e-7 per sample)
FORCE_GAIN = 0.1  # the force estimate's filter gain a (derivation note D29)
OMEGA_MAX = 0.6  # rad/s: the design current's fastest sinusoid (its rate bound = current_max x this)
ACCELERATION_MAX = np.array([0.5] * 3 + [1.0] * 3 + [5.0] * 4)  # the drag-error term's acceleration bound
# one period's change of acceleration the inertia-error term covers (m/s^2, rad/s^2): measured up to 0.75,
# 0.1, 3.8 (vehicle linear, angular, arm) in a 0.3 m/s paper run with the robust rows
ACCELERATION_STEP = np.array([1.0] * 3 + [0.5] * 3 + [10.0] * 4)


@dataclass(frozen=True)
class RobustDesign:
    force: ForceEstimatorConfig
    disturbance: DisturbanceDesign


def design_noise_std(scenario) -> float:
    """The normal-force noise's standard deviation the estimate is designed for (N): the sensor's force
    noise (noise_rel x the largest f_d, and noise_abs), projected on the normal."""
    s = scenario.sensor
    (_, _), (_, f_d_max) = scenario.force.f_d.extrema(0.0, scenario.duration)
    return math.hypot(float(s.noise_rel) * float(f_d_max), float(s.noise_abs))


def robust_design(assembly: Assembly) -> RobustDesign:
    sc = assembly.scenario
    c = sc.contact
    k_lo, k_hi = (float(c.k_range[0]), float(c.k_range[1])) if c.k_range is not None else (c.k_hat, c.k_hat)
    force = ForceEstimatorConfig(
        noise_std=design_noise_std(sc),
        n_sigma=N_SIGMA,
        gain=FORCE_GAIN,
        law_exponent=ContactLawEstimate.EXP[c.law],
        k_lo=k_lo,
        k_hi=k_hi,
        dphi_lo=assembly.dphi_lo,
        dphi_hi=assembly.dphi_hi,
    )
    dist = sc.dynamic.disturbance
    cmax = current_peak(sc) if dist.current_max is None else np.asarray(dist.current_max, float)
    eps = float(dist.model_error)
    model, q0 = assembly.model_nominal, np.asarray(assembly.q0)
    vertices, box = initial_disturbance_set(model, q0, cmax, eps, eps)
    increment = disturbance_increment(
        model,
        q0,
        cmax,
        cmax * OMEGA_MAX,
        np.asarray(sc.current.gusts.std, float) * np.ones(3),
        float(sc.current.gusts.tau),
        eps,
        ACCELERATION_MAX,
        1.0 / float(sc.rates.controller_hz),
        N_SIGMA,
    )
    return RobustDesign(force, DisturbanceDesign(increment, vertices, box, eps * ACCELERATION_STEP))
