"""Scenario file schema: every key with its type, range, default and description, and the validation
of a raw (YAML) mapping against it, including the paper's conditions that a file alone decides.

validate_dict(raw) -> completed copy (defaults filled) or ScenarioError naming the failed condition.

Validated conditions (paper Section III-A, derivation note D18):
  * every gain/bound positive, rates consistent (physics_dt divides the controller periods);
  * force: f_d - Mlo_f > f_min > 0   ("contact loss is excluded")
           f_d + Mhi_f < f_max       ("excessive force is excluded")
  * 0 < dPhi_lo <= dPhi_hi (Section III-A), f_min < f_max;
  * initial errors strictly inside the bounds: -Mlo_i < e_i(0) < Mhi_i  (paper eq. (11) at t=0).
    The force part e_f(0) = f0 - f_d is known from the file and is checked here; the full vector is
    checked by uvms_scenario.assembly once the initial state is known.
"""

from __future__ import annotations

import copy
import math

import numpy as np


class ScenarioError(ValueError):
    """Invalid scenario; the message names the failed condition."""


POS = (0.0, math.inf, False)  # open lower bound at 0
NONNEG = (0.0, math.inf, True)
ANY = (-math.inf, math.inf, True)

# dotted key -> (type, (lo, hi, lo_inclusive), default or REQUIRED, description)
REQUIRED = object()
SCHEMA = {
    "name": (str, None, REQUIRED, "scenario name"),
    "description": (str, None, "", "free text"),
    "duration": (float, POS, REQUIRED, "simulated time, s"),
    "seed": (int, NONNEG, 0, "RNG seed (sensor noise)"),
    "rates.physics_dt": (float, (0.0, 0.01, False), 1e-3, "plant integration step, s"),
    "rates.controller_hz": (float, (1.0, 2000.0, True), 100.0, "torque (dynamic CBF) layer rate, Hz"),
    "rates.kinematic_hz": (float, (1.0, 2000.0, True), 100.0, "kinematic CBF layer rate, Hz"),
    "contact.law": (str, ("quadratic", "hertz", "linear"), "quadratic", "force law Phi"),
    "contact.k": (float, POS, REQUIRED, "true stiffness (plant), N/m^p"),
    "contact.k_hat": (float, POS, REQUIRED, "controller's stiffness estimate, N/m^p"),
    "contact.dphi_lo": (float, POS, REQUIRED, "lower bound on Phi'(chi) on the safe set, N/m (paper III-A)"),
    "contact.dphi_hi": (float, POS, REQUIRED, "upper bound on Phi'(chi) on the safe set, N/m (paper III-A)"),
    "contact.friction": (float, NONNEG, 0.0, "Coulomb-like friction coefficient of the plant contact"),
    "contact.plane.p_s_I": ((list, str), None, "auto", "[x,y,z] or 'auto' = EE position at plant.q_guess"),
    "contact.plane.n_s_I": (list, None, [1.0, 0.0, 0.0], "inward normal in {I}"),
    "contact.plane.t1_I": (list, None, [0.0, 1.0, 0.0], "tangent direction of e_y"),
    "contact.plane.t2_I": (list, None, [0.0, 0.0, 1.0], "tangent direction of e_z"),
    "force.f0": (float, POS, REQUIRED, "initial normal force f(0), N"),
    "force.f_d": (float, POS, REQUIRED, "desired normal force f_d, N (constant)"),
    "force.f_min": (float, POS, REQUIRED, "lower force limit f_min (paper f*_lo), N"),
    "force.f_max": (float, POS, REQUIRED, "upper force limit f_max (paper f*_hi), N"),
    "bounds.M_lo": (list, POS, REQUIRED, "lower error bounds Mlo for [f,y,z,o1,o2,o3] (paper eq. (11))"),
    "bounds.M_hi": (list, POS, REQUIRED, "upper error bounds Mhi for [f,y,z,o1,o2,o3] (paper eq. (11))"),
    "trajectory.type": (str, ("hold", "circle", "figure8"), "figure8", "in-plane reference shape"),
    "trajectory.amplitude": (list, NONNEG, [0.03, 0.02], "in-plane amplitudes along (t1, t2), m"),
    "trajectory.period": (float, POS, 40.0, "period of the in-plane reference, s"),
    "trajectory.ramp": (float, NONNEG, 5.0, "smooth start (C1 ramp of the amplitude), s"),
    "trajectory.R_d_IE": (list, None, [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "desired EE orientation"),
    "current.amplitude": (list, ANY, [0.1, 0.1, 0.1], "sea current amplitude per {I} axis, m/s"),
    "current.omega": (float, NONNEG, math.pi / 25.0, "v_current_I = A sin(omega t), rad/s"),
    "sensor.noise_rel": (float, (0.0, 1.0, True), 0.05, "F/T noise std, fraction of the signal"),
    "sensor.noise_abs": (float, NONNEG, 0.0, "additional absolute F/T noise std, N"),
    "kinematic.cbf_enabled": (bool, None, True, "switch: kinematic CBF (ablation)"),
    "kinematic.gamma": (float, POS, REQUIRED, "nominal e_dot_c = -gamma e (paper eq. (12))"),
    "kinematic.nominal_feedforward": (
        bool,
        None,
        True,
        "nominal task velocity includes the reference rates f_d_dot, p_d_dot, "
        "omega_d (paper eq. (12)); false = pure regulator -gamma e "
        "(harder variant: tracking lag ~ |p_d_dot|/gamma)",
    ),
    "kinematic.alpha": (list, POS, REQUIRED, "class-K gains a_i: alpha_i(b) = a_i b"),
    "kinematic.force_filter_tau": (float, NONNEG, 0.0, "1st-order filter on measured f, s (0: off)"),
    "kinematic.w_vehicle_lin": (float, POS, 10.0, "pseudo-inverse weight, vehicle linear DOFs"),
    "kinematic.w_vehicle_ang": (float, POS, 20.0, "pseudo-inverse weight, vehicle angular DOFs"),
    "kinematic.w_arm": (float, POS, 1.0, "pseudo-inverse weight, arm joints"),
    "kinematic.damping": (float, NONNEG, 1e-4, "damping mu^2 of the pseudo-inverse"),
    "kinematic.k_joint_limit": (float, NONNEG, 0.05, "null-space gain, joint-limit avoidance"),
    "kinematic.k_manip": (float, NONNEG, 0.0, "null-space gain, manipulability gradient"),
    "kinematic.k_level": (float, NONNEG, 0.5, "null-space gain, vehicle roll/pitch levelling"),
    "kinematic.zeta_r_dot_tau": (float, NONNEG, 0.05, "filter time constant of d/dt zeta_r, s"),
    "kinematic.joint_min": (
        list,
        ANY,
        [0.0, 0.0, 0.0, 0.0],
        "arm joint lower limits, rad (Reach Alpha 5 SDK)",
    ),
    "kinematic.joint_max": (
        list,
        ANY,
        [6.3, 3.8, 3.5, 6.2],
        "arm joint upper limits, rad (Reach Alpha 5 SDK)",
    ),
    "kinematic.L_cond_max": (float, POS, 1e3, "guard: damped solve with L if cond(L) exceeds this"),
    "dynamic.K_v": (list, POS, REQUIRED, "velocity-error gain of tau_des (10,), 1/s"),
    "dynamic.K_i": (list, NONNEG, [0.0] * 10, "integral gain on the velocity error (10,), 1/s^2"),
    "dynamic.sigma_max": (float, POS, 0.2, "clamp of the velocity-error integral (m, rad)"),
    "dynamic.rho": (list, POS, REQUIRED, "velocity bounds rho (10,) (paper eq. (22))"),
    "dynamic.delta_bar": (
        list,
        NONNEG,
        REQUIRED,
        "per-DOF disturbance bounds (10,) (paper eq. (26), per DOF)",
    ),
    "dynamic.velocity_cbf.enabled": (bool, None, True, "switch: velocity CBF row"),
    "dynamic.velocity_cbf.alpha": (float, POS, REQUIRED, "alpha_v(b) = a_v b"),
    "dynamic.energy_cbf.enabled": (bool, None, True, "switch: energy CBF row"),
    "dynamic.energy_cbf.alpha": (float, POS, REQUIRED, "alpha_d(b) = a_d b"),
    "dynamic.energy_cbf.gamma_d": (float, POS, REQUIRED, "gamma of b_d (paper eq. (30))"),
    "dynamic.energy_cbf.eta": (
        float,
        (50.0, math.inf, True),
        50.0,
        "soft-min sharpness (derivation note D10: >= 50)",
    ),
    "dynamic.slack_weight": (float, POS, 1.0, "quadratic weight of CBF-row slacks"),
    "dynamic.slack_weight_linear": (float, POS, 1e3, "linear (exact-penalty) weight of CBF-row slacks"),
    "dynamic.actuator_limits": (bool, None, True, "thrust box (via B f) and joint effort rows"),
    "dynamic.joint_effort_max": (float, POS, 9.0, "joint effort limit, N m"),
    "dynamic.contact_wrench": (str, ("normal", "full"), "normal", "lambda_I used by the torque layer"),
    "dynamic.qp_weighting": (
        str,
        ("inertia", "identity"),
        "inertia",
        "QP objective weight W (see dynamic_cbf)",
    ),
    "dynamic.controller_knows_current": (bool, None, False, "nominal d uses the true current (else 0)"),
    "dynamic.osqp.eps_abs": (float, POS, 1e-8, "OSQP eps_abs (derivation note D17)"),
    "dynamic.osqp.eps_rel": (float, POS, 1e-8, "OSQP eps_rel (derivation note D17)"),
    "dynamic.osqp.max_iter": (int, POS, 10000, "OSQP iteration cap"),
    "dynamic.osqp.polishing": (bool, None, True, "OSQP polishing (derivation note D17)"),
    "dynamic.osqp.eps_fast": (
        float,
        POS,
        1e-5,
        "first-pass OSQP eps_abs = eps_rel (with polishing); re-solved at "
        "eps_abs/eps_rel if polishing fails or a row check fails (derivation note D17)",
    ),
    "dynamic.osqp.check_termination": (int, POS, 10, "OSQP check_termination interval (iterations)"),
    "dynamic.residual_tol": (float, POS, 1e-6, "max accepted row violation after solve (else fallback)"),
    "plant.q_guess": (list, None, REQUIRED, "initial configuration guess (11,) for solve_initial_contact"),
    "plant.nominal_overrides": (dict, None, {}, "ModelParams overrides for the controller's model"),
    "plant.true_overrides": (dict, None, {}, "ModelParams overrides for the simulated (true) plant"),
    "plant.nominal_params_file": (
        str,
        None,
        "default",
        "controller model YAML: 'default', 'perturbed' or a path",
    ),
    "plant.true_params_file": (
        str,
        None,
        "perturbed",
        "simulated plant YAML: 'default', 'perturbed' or a path",
    ),
}

N_DOF = 10  # generalized velocity zeta: 6 vehicle + 4 arm
N_TASK = 6  # task errors e = [e_f, e_y, e_z, e_o (3)]
N_JOINTS = 4
LIST_LEN = {
    "kinematic.joint_min": N_JOINTS,
    "kinematic.joint_max": N_JOINTS,
    "bounds.M_lo": N_TASK,
    "bounds.M_hi": N_TASK,
    "kinematic.alpha": N_TASK,
    "dynamic.K_v": N_DOF,
    "dynamic.K_i": N_DOF,
    "dynamic.delta_bar": N_DOF,
    "dynamic.rho": N_DOF,
    "plant.q_guess": N_DOF + 1,
    "trajectory.amplitude": 2,
    "current.amplitude": 3,
    "contact.plane.n_s_I": 3,
    "contact.plane.t1_I": 3,
    "contact.plane.t2_I": 3,
}


def get_dotted(d, dotted):
    cur = d
    for k in dotted.split("."):
        if not isinstance(cur, dict) or k not in cur:
            return None, False
        cur = cur[k]
    return cur, True


def set_dotted(d, dotted, v):
    ks = dotted.split(".")
    cur = d
    for k in ks[:-1]:
        cur = cur.setdefault(k, {})
    cur[ks[-1]] = v


SECTIONS = frozenset(".".join(key.split(".")[:i]) for key in SCHEMA for i in range(1, key.count(".") + 1))


def _walk(d, prefix=""):
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key in SECTIONS:
            yield from _walk(v, key + ".")
        else:
            yield key, v


def validate_dict(raw: dict) -> dict:
    """Return a completed copy of raw (defaults filled) or raise ScenarioError."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario file must be a mapping")
    for key, _ in _walk(raw):
        if key not in SCHEMA:
            raise ScenarioError(f"unknown parameter '{key}'")
    out = copy.deepcopy(raw)
    for key, (typ, rng, default, desc) in SCHEMA.items():
        v, present = get_dotted(raw, key)
        if not present:
            if default is REQUIRED:
                raise ScenarioError(f"missing required parameter '{key}' ({desc})")
            set_dotted(out, key, copy.deepcopy(default))
            continue
        if typ is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
            set_dotted(out, key, v)
        if typ is float and isinstance(v, str):
            try:
                v = float(v)
                set_dotted(out, key, v)
            except ValueError:
                pass
        types = typ if isinstance(typ, tuple) else (typ,)
        if not isinstance(v, types) or (typ in (int, float) and isinstance(v, bool)):
            raise ScenarioError(f"parameter '{key}' must be {typ}, got {type(v).__name__} ({desc})")
        if isinstance(rng, tuple) and len(rng) == 3 and not isinstance(rng[0], str):
            lo, hi, lo_inc = rng
            vals = v if isinstance(v, list) else [v]
            if key in LIST_LEN and len(vals) != LIST_LEN[key]:
                raise ScenarioError(f"parameter '{key}' must have {LIST_LEN[key]} entries, got {len(vals)}")
            for x in vals:
                try:
                    x = float(x)
                except (TypeError, ValueError):
                    raise ScenarioError(f"parameter '{key}' entries must be numbers")
                if not math.isfinite(x):
                    raise ScenarioError(f"parameter '{key}' must be finite")
                if (x < lo or (x == lo and not lo_inc)) or x > hi:
                    cond = f"{'>=' if lo_inc else '>'} {lo}" + (f" and <= {hi}" if math.isfinite(hi) else "")
                    raise ScenarioError(f"parameter '{key}' = {x} violates range: must be {cond} ({desc})")
        elif isinstance(rng, tuple) and isinstance(rng[0], str):
            if v not in rng:
                raise ScenarioError(f"parameter '{key}' = {v!r} must be one of {rng}")
        if key in LIST_LEN and isinstance(v, list) and len(v) != LIST_LEN[key]:
            raise ScenarioError(f"parameter '{key}' must have {LIST_LEN[key]} entries, got {len(v)}")
    _check_conditions(out)
    return out


def _check_conditions(d):
    f_d, f_min, f_max, f0 = (d["force"][k] for k in ("f_d", "f_min", "f_max", "f0"))
    M_lo, M_hi = np.array(d["bounds"]["M_lo"], float), np.array(d["bounds"]["M_hi"], float)
    if not f_min < f_max:
        raise ScenarioError(f"condition f_min < f_max fails: f_min={f_min}, f_max={f_max}")
    if not f_d - M_lo[0] > f_min:
        raise ScenarioError(
            f"condition f_d - Mlo_f > f_min fails: f_d - Mlo_f = {f_d - M_lo[0]:.6g} is not > f_min = "
            f"{f_min} "
            "(contact loss not excluded; paper Section III-A, derivation note D18)"
        )
    if not f_d + M_hi[0] < f_max:
        raise ScenarioError(
            f"condition f_d + Mhi_f < f_max fails: f_d + Mhi_f = {f_d + M_hi[0]:.6g} "
            f"is not < f_max = {f_max} "
            "(excessive force not excluded; paper Section III-A)"
        )
    e_f0 = f0 - f_d
    if not -M_lo[0] < e_f0 < M_hi[0]:
        raise ScenarioError(
            f"condition -Mlo_f < e_f(0) < Mhi_f fails: e_f(0) = f0 - f_d = {e_f0:.6g}, bounds "
            f"(-{M_lo[0]}, {M_hi[0]}) (paper eq. (11) at t=0, derivation note D18)"
        )
    c = d["contact"]
    if not c["dphi_lo"] <= c["dphi_hi"]:
        raise ScenarioError(f"condition dPhi_lo <= dPhi_hi fails: {c['dphi_lo']} > {c['dphi_hi']}")
    for key in ("rates.controller_hz", "rates.kinematic_hz"):
        hz = get_dotted(d, key)[0]
        ratio = 1.0 / (hz * d["rates"]["physics_dt"])
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ScenarioError(f"condition '{key}' period is a multiple of physics_dt fails (ratio {ratio})")
    R = np.array(d["trajectory"]["R_d_IE"], float)
    if R.shape != (3, 3) or np.linalg.norm(R.T @ R - np.eye(3)) > 1e-6 or np.linalg.det(R) < 0:
        raise ScenarioError("condition trajectory.R_d_IE is a rotation matrix fails")
    amp = np.abs(np.array(d["trajectory"]["amplitude"]))
    if np.any(amp > 1.0):  # a reference beyond 1 m leaves the arm's workspace around the contact point
        raise ScenarioError("condition trajectory amplitude <= 1 m fails")
    n = np.array(d["contact"]["plane"]["n_s_I"], float)
    if np.linalg.norm(n) < 1e-9:
        raise ScenarioError("condition contact.plane.n_s_I non-zero fails")
