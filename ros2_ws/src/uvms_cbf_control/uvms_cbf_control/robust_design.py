"""The robust profile's design values, built once from a scenario's assembly: the force estimate's
configuration (derivation note D29) and the disturbance set the rows assume (derivation note D30)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_scenario.assembly import Assembly
from uvms_scenario.design_envelope import design_noise_std, disturbance_increment, initial_disturbance_set

from .force_estimate import ForceEstimatorConfig
from .kinematic_cbf import ContactLawEstimate
from .period_disturbance import DisturbanceClaim, DisturbanceDesign

FORCE_GAIN = 0.1  # the force estimate's filter gain a (derivation note D29)
OMEGA_MAX = 0.6  # rad/s: design.current_rate_max when absent = current_max x this
ACCELERATION_MAX = np.array([0.5] * 3 + [1.0] * 3 + [5.0] * 4)  # the drag-error term's acceleration bound
# one period's change of acceleration the inertia-error term covers (m/s^2, rad/s^2): measured up to 0.75,
# 0.1, 3.8 (vehicle linear, angular, arm) in a 0.3 m/s paper run with the robust rows
ACCELERATION_STEP = np.array([1.0] * 3 + [0.5] * 3 + [10.0] * 4)


@dataclass(frozen=True)
class RobustDesign:
    force: ForceEstimatorConfig
    disturbance: DisturbanceDesign
    first_period_bound: np.ndarray  # (10,) |xi_i(t_1)| the first period's rows state (>= 1; > 1: ISS)
    notes: tuple  # one line per DOF whose first period is input-to-state safe, for people
    max_delay: float = 0.05  # s: the largest state-to-application lag the rows are designed for (D32)


DOF_LABELS = ("surge", "sway", "heave", "roll", "pitch", "yaw", "joint_1", "joint_2", "joint_3", "joint_4")


def first_period_bound(assembly: Assembly, disturbance: DisturbanceDesign, eps_f0: float) -> np.ndarray:
    """max(1, mu_i) per DOF: mu_i = (dt / rho_i) x the first period's worst acceleration of DOF i (the
    design's initial set at q0, at rest; the force estimate's first bound eps_f0), derivation note D30."""
    sc = assembly.scenario
    model, q0 = assembly.model_nominal, np.asarray(assembly.q0)
    terms = model.terms(q0, np.zeros(len(q0) - 1))
    J_t_n = terms.J[:3].T @ np.asarray(assembly.plane.n_s_I, float)
    d = disturbance
    claim = DisturbanceClaim(
        np.zeros(len(J_t_n)), d.initial_vectors, d.initial_box, J_t_n, eps_f0, d.inertia_step, True
    )
    dt = 1.0 / float(sc.rates.controller_hz)
    mu = dt / np.asarray(sc.dynamic.rho, float) * claim.accel_bound(np.linalg.inv(terms.M))
    return np.maximum(1.0, mu)


def first_bound_of_force(config: ForceEstimatorConfig, chi0: float) -> float:
    """The force estimate's bound at its first sample: at most the noise bound and the contact law's
    half-width at the initial deformation (ForceEstimator, derivation note D29)."""
    c = chi0**config.law_exponent if chi0 > 0 else 0.0
    return min(config.n_sigma * config.noise_std, 0.5 * (config.k_hi - config.k_lo) * c)


def robust_design(assembly: Assembly) -> RobustDesign:
    """The robust profile's design values from the scenario's design envelope (never the true current)."""
    sc = assembly.scenario
    design = sc.design
    c = sc.contact
    k_lo, k_hi = (float(c.k_range[0]), float(c.k_range[1])) if c.k_range is not None else (c.k_hat, c.k_hat)
    force = ForceEstimatorConfig(
        noise_std=design_noise_std(sc),
        n_sigma=float(design.noise_sigmas),
        gain=FORCE_GAIN,
        law_exponent=ContactLawEstimate.EXP[c.law],
        k_lo=k_lo,
        k_hi=k_hi,
        dphi_lo=assembly.dphi_lo,
        dphi_hi=assembly.dphi_hi,
    )
    cmax = np.asarray(design.current_max, float)
    rate = cmax * OMEGA_MAX if design.current_rate_max is None else np.asarray(design.current_rate_max, float)
    eps = float(design.model_error)
    model, q0 = assembly.model_nominal, np.asarray(assembly.q0)
    vertices, box = initial_disturbance_set(model, q0, cmax, eps, design.restoring_error)
    increment = disturbance_increment(
        model,
        q0,
        cmax,
        rate,
        np.asarray(design.gust_std, float),
        float(design.gust_tau),
        eps,
        ACCELERATION_MAX,
        1.0 / float(sc.rates.controller_hz),
        float(design.noise_sigmas),
    )
    # the inertia part over a longer shift (the free-running graph, D32): |zeta_dot| <= ACCELERATION_MAX,
    # the drag term's assumption (checked on every measured period), bounds any change of acceleration by
    # twice it
    disturbance = DisturbanceDesign(
        increment, vertices, box, eps * ACCELERATION_STEP, eps * 2.0 * ACCELERATION_MAX, ACCELERATION_MAX
    )
    p_e0, _ = model.forward_kinematics(q0)
    chi0 = float(np.asarray(assembly.plane.n_s_I) @ (np.asarray(p_e0) - np.asarray(assembly.plane.p_s_I)))
    first = first_period_bound(assembly, disturbance, first_bound_of_force(force, chi0))
    notes = tuple(
        f"{DOF_LABELS[i]}: the first period's disturbance (design envelope, nothing measured yet) can move "
        f"xi by up to {first[i]:.3g} at {sc.rates.controller_hz:g} Hz; its velocity row is input-to-state "
        f"safe for that period (|xi| <= {first[i]:.3g} stated), certified from the second period on"
        for i in np.nonzero(first > 1.0)[0]
    )
    return RobustDesign(force, disturbance, first, notes, float(design.max_delay))
