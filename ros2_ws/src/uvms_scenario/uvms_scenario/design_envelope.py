"""What the robust controller may assume, derived once from the design envelope (the current box, model
error and sensor noise the controller is designed for, never the true current), pure numpy (derivation
notes D29, D30).

design_noise_std: the normal-force noise the force estimate is designed for.
first_force_interval: the worst case of the force estimate's first interval over the noise.

initial_disturbance_set: the disturbance of the first period, at rest at the initial posture q0 - the
  nominal drag of a current at each corner of the design box (the drag is convex in the relative speed,
  so the corners carry the largest magnitudes), as vertices, plus a per-DOF box of the model error on
  that drag and on the restoring forces (derivation note D8's (1 + eps) |d| + eps |g|, with the
  restoring error its own fraction).
disturbance_increment: a per-DOF bound of one control period's change of the disturbance: the drag's
  sensitivity to the current (finite differences at the corners of the box) times the current's change
  over a period (the design's rate plus n_sigma standard deviations of a gust increment), scaled by
  (1 + model error), plus the same model error on the drag's change from the vehicle's own acceleration
  (the design's acceleration bound). The inertia's model error on one period's change of acceleration is
  the rows' own term (uvms_cbf_control.period_disturbance: model error x the design's acceleration step).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

CORNERS = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
NUMERICAL_FLOOR = 1e-6  # N, N m: the one-period change the rectangle rule and rounding leave on a DOF no
# modelled term reaches (the wrist roll: its measured disturbance moves by 1e-10 .. 1e-9)


def _drag_at_rest(model, q0, v_current_I) -> np.ndarray:
    n = len(q0) - 1
    return np.asarray(model.terms(np.asarray(q0, float), np.zeros(n), np.asarray(v_current_I, float)).d)


def initial_disturbance_set(model, q0, current_max, model_error: float, restoring_error):
    """(vertices (8, n), box (n,)): delta at rest at q0 in conv(vertices) + box, for a current in the box
    |v_c,j| <= current_max_j, the drag's model error up to model_error (a fraction of the corners'
    largest drag per DOF) and the restoring forces' error restoring_error = [N per vehicle force axis,
    N m per vehicle moment axis] (the arm's restoring torques: model_error x their nominal value)."""
    q0 = np.asarray(q0, float)
    cmax = np.asarray(current_max, float)
    vertices = np.array([_drag_at_rest(model, q0, cmax * s) for s in CORNERS])
    g = np.asarray(model.terms(q0, np.zeros(len(q0) - 1)).g)
    f_err, m_err = (float(v) for v in restoring_error)
    restoring = np.concatenate([[f_err] * 3, [m_err] * 3, float(model_error) * np.abs(g[6:])])
    box = float(model_error) * np.abs(vertices).max(axis=0) + restoring
    return vertices, box


def disturbance_increment(
    model,
    q0,
    current_max,
    current_rate_max,
    gust_std,
    gust_tau: float,
    model_error: float,
    acceleration_max,
    dt: float,
    n_sigma: float = 5.0,
) -> np.ndarray:
    """Per-DOF bound (n,) of |delta(t + dt) - delta(t)| (see the module docstring). current_rate_max,
    gust_std: (3,) per {I} axis; gust_tau: the gusts' correlation time (s); acceleration_max: (n,) the
    bound of the generalized acceleration the drag's model error is taken at."""
    q0 = np.asarray(q0, float)
    n = len(q0) - 1
    cmax = np.asarray(current_max, float)
    gust_step = (
        n_sigma * np.asarray(gust_std, float) * math.sqrt(2.0 * dt / gust_tau)
        if gust_tau > 0
        else np.zeros(3)
    )
    dv = np.asarray(current_rate_max, float) * dt + gust_step  # the current's change over one period
    h = 1e-4
    worst = np.zeros(n)
    for s in CORNERS:
        v = cmax * s
        base = _drag_at_rest(model, q0, v)
        change = np.zeros(n)
        for j in range(3):
            e = np.zeros(3)
            e[j] = h
            change += np.abs((_drag_at_rest(model, q0, v + e) - base) / h) * dv[j]
        worst = np.maximum(worst, change)
    # the drag's model error on the vehicle's own change of velocity over a period
    zeta_step = np.asarray(acceleration_max, float) * dt
    own = np.zeros(n)
    for s in CORNERS:
        v = cmax * s
        base = _drag_at_rest(model, q0, v)
        moved = np.asarray(model.terms(q0, zeta_step, v).d)
        own = np.maximum(own, np.abs(moved - base))
    return (1.0 + float(model_error)) * worst + float(model_error) * own + NUMERICAL_FLOOR


def design_noise_std(scenario) -> float:
    """The normal-force noise's standard deviation the force estimate is designed for (N):
    design.ft_noise_std, else the sensor's force noise (noise_rel x the largest f_d, and noise_abs)."""
    if scenario.design.ft_noise_std is not None:
        return float(scenario.design.ft_noise_std)
    s = scenario.sensor
    (_, _), (_, f_d_max) = scenario.force.f_d.extrema(0.0, scenario.duration)
    return math.hypot(float(s.noise_rel) * float(f_d_max), float(s.noise_abs))


def first_force_interval(f0: float, chi0: float, noise_bound: float, k_lo: float, k_hi: float, p: float):
    """The interval the force estimate can start from, whatever the first sample's noise (|n| <= n_bar):
    [max(f0 - 2 n_bar, k_lo chi0^p), min(f0 + 2 n_bar, k_hi chi0^p)] (the first measurement's interval
    [f_m - n_bar, f_m + n_bar] with f_m within n_bar of f0, met with the contact law's; derivation note
    D29)."""
    c = chi0**p if chi0 > 0 else 0.0
    return max(f0 - 2.0 * noise_bound, k_lo * c), min(f0 + 2.0 * noise_bound, k_hi * c)
