"""Scenario file schema: every key with its type, range, default and description, and the validation
of a raw (YAML) mapping against it, including every condition that the file alone decides.

validate_dict(raw) -> completed copy (defaults filled) or ScenarioError naming the failed condition and,
in ScenarioError.key, the dotted key it concerns (load_scenario turns that into file:line).

Validated conditions (paper Section III-A, derivation note D18):
  * types, list lengths, ranges and choices of every key; unknown keys (with a did-you-mean);
  * rates consistent (physics_dt divides the controller periods);
  * force, for every t in [0, duration] of the f_d profile (exact extrema of the profile):
        f_d(t) - Mlo_f > f_min > 0   ("contact loss is excluded")
        f_d(t) + Mhi_f < f_max       ("excessive force is excluded")
    and -Mlo_f < e_f(0) = f0 - f_d(0) < Mhi_f (paper eq. (11) at t = 0);
  * stiffness: Phi' bounds derived from contact.k_range, the contact law and [f_min, f_max] (explicit
    dphi_lo / dphi_hi must cover them); the true k, every scheduled k and k_hat inside k_range unless
    contact.allow_k_outside_range;
  * a disturbance bound: dynamic.delta_bar given, or dynamic.disturbance to derive it from (checked
    against the scenario's own current once the model is known: uvms_scenario.assembly);
  * the initial errors (with the initial: offsets) strictly inside their bounds: uvms_scenario.assembly,
    once the initial state is solved.
"""

from __future__ import annotations

import copy
import difflib
import math
from dataclasses import dataclass

import numpy as np


class ScenarioError(ValueError):
    """Invalid scenario; the message names the failed condition, ``key`` the dotted key (or None)."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


POS = (0.0, math.inf, False)  # open lower bound at 0
NONNEG = (0.0, math.inf, True)
ANY = (-math.inf, math.inf, True)
REQUIRED = object()  # no default: the file must give the key
OPTIONAL = object()  # no default: absent means None (derived or not used)

N_DOF = 10  # generalized velocity zeta: 6 vehicle + 4 arm
N_TASK = 6  # task errors e = [e_f, e_y, e_z, e_o (3)]
N_JOINTS = 4


@dataclass(frozen=True)
class Key:
    type: type | tuple  # float, int, bool, str, list, dict, or a tuple of alternatives
    range: tuple | None  # (lo, hi, lo_inclusive) for numbers (each entry of a list); choices for str
    default: object  # a value, REQUIRED or OPTIONAL
    desc: str
    length: int | None = None  # required length of a list


SCHEMA = {
    "name": Key(str, None, REQUIRED, "scenario name"),
    "description": Key(str, None, "", "free text"),
    "duration": Key(float, POS, REQUIRED, "simulated time, s"),
    "seed": Key(int, NONNEG, 0, "RNG seed (sensor noise)"),
    "rates.physics_dt": Key(float, (0.0, 0.01, False), 0.001, "plant integration step, s"),
    "rates.controller_hz": Key(float, (1.0, 2000.0, True), 100.0, "torque (dynamic CBF) layer rate, Hz"),
    "rates.kinematic_hz": Key(float, (1.0, 2000.0, True), 100.0, "kinematic CBF layer rate, Hz"),
    "contact.law": Key(str, ("quadratic", "hertz", "linear"), "quadratic", "force law Phi"),
    "contact.k": Key(float, POS, REQUIRED, "true stiffness (plant), N/m^p"),
    "contact.k_hat": Key(float, POS, REQUIRED, "controller's stiffness estimate, N/m^p"),
    "contact.dphi_lo": Key(
        float,
        POS,
        OPTIONAL,
        "lower bound of Phi'(chi) on the safe set, N/m (paper Section III-A); default derived from k_range",
    ),
    "contact.dphi_hi": Key(
        float,
        POS,
        OPTIONAL,
        "upper bound of Phi'(chi) on the safe set, N/m (paper Section III-A); default derived from k_range",
    ),
    "contact.k_range": Key(
        list,
        POS,
        OPTIONAL,
        "[lo, hi] interval of the true stiffness the controller is designed for, N/m^p",
        2,
    ),
    "contact.k_schedule": Key(
        list,
        None,
        [],
        "[[t, k], ...]: the true stiffness is k from time t on (a softer or harder patch of wall)",
    ),
    "contact.allow_k_outside_range": Key(
        bool, None, False, "accept a true k (or scheduled k) outside k_range (robustness studies)"
    ),
    "contact.friction": Key(float, NONNEG, 0.0, "Coulomb-like friction coefficient of the plant contact"),
    "contact.plane.p_s_I": Key((list, str), None, "auto", "[x,y,z] or 'auto' = EE position at plant.q_guess"),
    "contact.plane.n_s_I": Key(list, None, [1.0, 0.0, 0.0], "inward normal in {I}", 3),
    "contact.plane.t1_I": Key(list, None, [0.0, 1.0, 0.0], "tangent direction of e_y", 3),
    "contact.plane.t2_I": Key(list, None, [0.0, 0.0, 1.0], "tangent direction of e_z", 3),
    "force.f0": Key(float, POS, REQUIRED, "initial normal force f(0), N"),
    "force.f_d": Key(
        (float, dict),
        None,
        REQUIRED,
        "desired normal force: a number (N, constant) or a profile {type: constant|ramp|sine|steps, ...}",
    ),
    "force.f_min": Key(float, POS, REQUIRED, "lower force limit f_min (paper f*_lo), N"),
    "force.f_max": Key(float, POS, REQUIRED, "upper force limit f_max (paper f*_hi), N"),
    "bounds.M_lo": Key(
        list, POS, REQUIRED, "lower error bounds Mlo for [f,y,z,o1,o2,o3] (paper eq. (11))", N_TASK
    ),
    "bounds.M_hi": Key(
        list, POS, REQUIRED, "upper error bounds Mhi for [f,y,z,o1,o2,o3] (paper eq. (11))", N_TASK
    ),
    "trajectory.type": Key(str, ("hold", "circle", "figure8"), "figure8", "in-plane reference shape"),
    "trajectory.amplitude": Key(list, NONNEG, [0.03, 0.02], "in-plane amplitudes along (t1, t2), m", 2),
    "trajectory.period": Key(float, POS, 40.0, "period of the in-plane reference, s"),
    "trajectory.ramp": Key(float, NONNEG, 5.0, "smooth start (C1 ramp of the amplitude), s"),
    "trajectory.R_d_IE": Key(list, None, [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "desired EE orientation"),
    "current.amplitude": Key(list, ANY, [0.1, 0.1, 0.1], "sea current amplitude per {I} axis, m/s", 3),
    "current.omega": Key(
        (float, list),
        NONNEG,
        math.pi / 25.0,
        "angular frequency of the sinusoid, rad/s: scalar or one per {I} axis [3]",
    ),
    "current.phase": Key(list, ANY, [0.0, 0.0, 0.0], "phase of the sinusoid per {I} axis, rad", 3),
    "current.bias": Key(list, ANY, [0.0, 0.0, 0.0], "constant part of the current per {I} axis, m/s", 3),
    "current.gusts.std": Key(
        list, NONNEG, [0.0, 0.0, 0.0], "stationary std of the Gauss-Markov gusts per {I} axis, m/s", 3
    ),
    "current.gusts.tau": Key(float, POS, 10.0, "correlation time of the gusts, s"),
    "current.gusts.seed": Key(int, NONNEG, 0, "seed of the gust generator"),
    "sensor.noise_rel": Key(
        float,
        (0.0, 1.0, True),
        0.05,
        "F/T noise std as a fraction of the largest f_d of the run (forces; x lever on torques)",
    ),
    "sensor.noise_abs": Key(float, NONNEG, 0.0, "additional absolute F/T noise std, N"),
    "sensor.bias": Key(
        list, ANY, [0.0] * 6, "constant F/T bias [N, N, N, N m, N m, N m] in the sensor frame", 6
    ),
    "kinematic.cbf_enabled": Key(bool, None, True, "switch: kinematic CBF (ablation)"),
    "kinematic.gamma": Key(float, POS, REQUIRED, "nominal e_dot_c = -gamma e (paper eq. (12))"),
    "kinematic.nominal_feedforward": Key(
        bool,
        None,
        True,
        "nominal task velocity includes the reference rates f_d_dot, p_d_dot, omega_d (paper eq. (12)); "
        "false = pure regulator -gamma e (harder variant: tracking lag ~ |p_d_dot|/gamma)",
    ),
    "kinematic.robust_force_channel": Key(
        bool,
        None,
        True,
        "force row of the kinematic filter robust over Phi' in [dphi_lo, dphi_hi] (derivation note "
        "D22); false: the constant-f_d form",
    ),
    "kinematic.alpha": Key(list, POS, REQUIRED, "class-K gains a_i: alpha_i(b) = a_i b", N_TASK),
    "kinematic.force_filter_tau": Key(float, NONNEG, 0.0, "1st-order filter on measured f, s (0: off)"),
    "kinematic.w_vehicle_lin": Key(float, POS, 10.0, "pseudo-inverse weight, vehicle linear DOFs"),
    "kinematic.w_vehicle_ang": Key(float, POS, 20.0, "pseudo-inverse weight, vehicle angular DOFs"),
    "kinematic.w_arm": Key(float, POS, 1.0, "pseudo-inverse weight, arm joints"),
    "kinematic.damping": Key(float, NONNEG, 0.0001, "damping mu^2 of the pseudo-inverse"),
    "kinematic.k_joint_limit": Key(float, NONNEG, 0.05, "null-space gain, joint-limit avoidance"),
    "kinematic.k_manip": Key(float, NONNEG, 0.0, "null-space gain, manipulability gradient"),
    "kinematic.k_level": Key(float, NONNEG, 0.5, "null-space gain, vehicle roll/pitch levelling"),
    "kinematic.zeta_r_dot_tau": Key(float, NONNEG, 0.05, "filter time constant of d/dt zeta_r, s"),
    "kinematic.joint_min": Key(
        list, ANY, [0.0, 0.0, 0.0, 0.0], "arm joint lower limits, rad (Reach Alpha 5 SDK)", N_JOINTS
    ),
    "kinematic.joint_max": Key(
        list, ANY, [6.3, 3.8, 3.5, 6.2], "arm joint upper limits, rad (Reach Alpha 5 SDK)", N_JOINTS
    ),
    "kinematic.joint_limit_cbf.enabled": Key(
        bool, None, True, "hard joint-limit rows on the arm rates of zeta_r (derivation note D25)"
    ),
    "kinematic.joint_limit_cbf.alpha": Key(
        float, POS, 1.0, "joint-limit rows: q_dot >= -alpha (q - q_min), q_dot <= alpha (q_max - q), 1/s"
    ),
    "kinematic.L_cond_max": Key(float, POS, 1000.0, "guard: damped solve with L if cond(L) exceeds this"),
    "dynamic.K_v": Key(list, POS, REQUIRED, "velocity-error gain of tau_des (10,), 1/s", N_DOF),
    "dynamic.K_i": Key(list, NONNEG, [0.0] * 10, "integral gain on the velocity error (10,), 1/s^2", N_DOF),
    "dynamic.sigma_max": Key(float, POS, 0.2, "clamp of the velocity-error integral (m, rad)"),
    "dynamic.rho": Key(list, POS, REQUIRED, "velocity bounds rho (10,) (paper eq. (22))", N_DOF),
    "dynamic.delta_bar": Key(
        list,
        NONNEG,
        OPTIONAL,
        "per-DOF disturbance bounds |delta_i| (10,); default derived from dynamic.disturbance "
        "(derivation note D8)",
        N_DOF,
    ),
    "dynamic.disturbance.current_max": Key(
        (list, str),
        NONNEG,
        OPTIONAL,
        "largest current speed per {I} axis the disturbance bound covers, m/s; 'auto': the scenario's own "
        "current peak |bias| + |amplitude| + 3 gust std (a controller told this run's current bound)",
        3,
    ),
    "dynamic.disturbance.model_error": Key(
        float,
        (0.0, 10.0, True),
        0.0,
        "relative model error added to the bound (fraction of drag and restoring terms)",
    ),
    "dynamic.disturbance_observer.enabled": Key(
        bool,
        None,
        False,
        "switch: momentum-based disturbance estimate in tau_des and the CBF rows (derivation note D26)",
    ),
    "dynamic.disturbance_observer.gain": Key(float, POS, 2.0, "observer bandwidth K_O, 1/s"),
    "dynamic.disturbance_observer.margin": Key(
        float,
        (0.0, 1.0, True),
        0.5,
        "with the observer on, the robust rows use margin x delta_bar for the estimation error",
    ),
    "dynamic.velocity_cbf.enabled": Key(bool, None, True, "switch: velocity CBF row"),
    "dynamic.velocity_cbf.alpha": Key(float, POS, REQUIRED, "alpha_v(b) = a_v b"),
    "dynamic.velocity_cbf.margin_cap": Key(
        float,
        (0.0, 1.0, False),
        0.5,
        "row_set prioritized: a velocity row's robust margin is used up to margin_cap x its interval "
        "radius; beyond, the DOF is reported margin-capped (derivation note D27)",
    ),
    "dynamic.energy_cbf.enabled": Key(bool, None, True, "switch: energy CBF row"),
    "dynamic.energy_cbf.alpha": Key(float, POS, REQUIRED, "alpha_d(b) = a_d b"),
    "dynamic.energy_cbf.gamma_d": Key(float, POS, REQUIRED, "gamma of b_d (paper eq. (30))"),
    "dynamic.energy_cbf.eta": Key(
        float, (50.0, math.inf, True), 50.0, "soft-min sharpness (derivation note D10: >= 50)"
    ),
    "dynamic.slack_weight": Key(float, POS, 1.0, "quadratic weight of CBF-row slacks"),
    "dynamic.slack_weight_linear": Key(float, POS, 1000.0, "linear (exact-penalty) weight of CBF-row slacks"),
    "dynamic.actuator_limits": Key(bool, None, True, "thrust box (via B f) and joint effort rows"),
    "dynamic.joint_effort_max": Key(float, POS, 9.0, "joint effort limit, N m"),
    "dynamic.contact_wrench": Key(str, ("normal", "full"), "normal", "lambda_I used by the torque layer"),
    "dynamic.qp_weighting": Key(
        str, ("inertia", "identity"), "inertia", "QP objective weight W (see dynamic_cbf)"
    ),
    "dynamic.slack_policy": Key(
        str,
        ("penalty", "staged"),
        "penalty",
        "CBF-row slack: 'penalty' (one solve, exact-penalty weights; slack is also bought where the rows "
        "could hold, derivation note D24) or 'staged' (rows hard, slack only when no solution keeps them, "
        "the velocity row relaxed before the energy row)",
    ),
    "dynamic.row_set": Key(
        str,
        ("paper", "prioritized", "robust"),
        "paper",
        "torque-QP CBF rows: 'paper' (velocity row on ||xi||, one energy row), 'prioritized' (energy rows "
        "per task group, sampled-data velocity rows per DOF, relaxed in priority order; derivation note D27) "
        "or 'robust' (tracking-error energy row, velocity rows on the measured disturbance, force estimate "
        "with a bound, certified per cycle; derivation notes D28-D31)",
    ),
    "dynamic.slack_priority_weights": Key(
        list,
        POS,
        [2.0e3, 1.5e3, 1.25e3, 1.0e3],
        "row_set prioritized: linear slack weights of the [velocity, force, position, orientation] rows "
        "(decreasing: the lowest-priority rows are relaxed first; derivation note D27)",
        4,
    ),
    "dynamic.controller_knows_current": Key(bool, None, False, "nominal d uses the true current (else 0)"),
    "dynamic.osqp.eps_abs": Key(float, POS, 1e-08, "OSQP eps_abs (derivation note D17)"),
    "dynamic.osqp.eps_rel": Key(float, POS, 1e-08, "OSQP eps_rel (derivation note D17)"),
    "dynamic.osqp.max_iter": Key(int, POS, 10000, "OSQP iteration cap"),
    "dynamic.osqp.polishing": Key(bool, None, True, "OSQP polishing (derivation note D17)"),
    "dynamic.osqp.eps_fast": Key(
        float,
        POS,
        1e-05,
        "first-pass OSQP eps_abs = eps_rel (with polishing); re-solved at eps_abs/eps_rel if polishing "
        "fails or a row check fails (derivation note D17)",
    ),
    "dynamic.osqp.check_termination": Key(int, POS, 10, "OSQP check_termination interval (iterations)"),
    "dynamic.residual_tol": Key(float, POS, 1e-06, "max accepted row violation after solve (else fallback)"),
    "plant.q_guess": Key(
        list, None, REQUIRED, "initial configuration guess (11,) for solve_initial_contact", N_DOF + 1
    ),
    "plant.nominal_overrides": Key(dict, None, {}, "ModelParams overrides for the controller's model"),
    "plant.true_overrides": Key(dict, None, {}, "ModelParams overrides for the simulated (true) plant"),
    "plant.nominal_params_file": Key(
        str, None, "default", "controller model YAML: 'default', 'perturbed' or a path"
    ),
    "plant.true_params_file": Key(
        str, None, "perturbed", "simulated plant YAML: 'default', 'perturbed' or a path"
    ),
    "initial.position_error": Key(list, ANY, [0.0, 0.0], "initial in-plane position error [e_y, e_z], m", 2),
    "initial.orientation_error": Key(
        list,
        ANY,
        [0.0, 0.0, 0.0],
        "initial tool orientation error, rotation vector in {I}, rad (e_o(0) = sin|phi| phi/|phi|)",
        3,
    ),
    "initial.velocity": Key(
        list, ANY, [0.0] * 10, "initial generalized velocity zeta(0) (10,): body twist, joint rates", N_DOF
    ),
}


SECTIONS = frozenset(".".join(key.split(".")[:i]) for key in SCHEMA for i in range(1, key.count(".") + 1))
TYPE_NAMES = {
    float: "a number",
    int: "an integer",
    bool: "true or false",
    str: "a string",
    list: "a list",
    dict: "a mapping",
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


def walk(d, prefix=""):
    """(dotted key, value) of every leaf of a raw mapping, descending only into schema sections."""
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key in SECTIONS:
            yield from walk(v, key + ".")
        else:
            yield key, v


def did_you_mean(key: str, known) -> str:
    close = difflib.get_close_matches(key, list(known), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _type_name(typ) -> str:
    types = typ if isinstance(typ, tuple) else (typ,)
    return " or ".join(TYPE_NAMES.get(t, t.__name__) for t in types)


def _coerce(key: str, spec: Key, v):
    """Type check (ints accepted for floats, bools never for numbers); returns the coerced value."""
    types = spec.type if isinstance(spec.type, tuple) else (spec.type,)
    if float in types and isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    if isinstance(v, bool) and (float in types or int in types) and bool not in types:
        raise ScenarioError(
            f"parameter '{key}' must be {_type_name(spec.type)}, got {v!r} ({spec.desc})", key
        )
    if not isinstance(v, types):
        raise ScenarioError(
            f"parameter '{key}' must be {_type_name(spec.type)}, got {type(v).__name__} {v!r} ({spec.desc})",
            key,
        )
    return v


def _check_range(key: str, spec: Key, v):
    rng = spec.range
    if isinstance(v, list) and spec.length is not None and len(v) != spec.length:
        raise ScenarioError(f"parameter '{key}' must have {spec.length} entries, got {len(v)}", key)
    if rng is None or isinstance(v, dict):
        return
    if isinstance(rng[0], str):
        if v not in rng:
            raise ScenarioError(
                f"parameter '{key}' = {v!r} must be one of {', '.join(rng)}{did_you_mean(str(v), rng)}", key
            )
        return
    if isinstance(v, str):  # the word of a (list, str) key, e.g. 'auto': checked in check_conditions
        return
    lo, hi, lo_inc = rng
    for x in v if isinstance(v, list) else [v]:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise ScenarioError(f"parameter '{key}' entries must be numbers, got {x!r}", key)
        if not math.isfinite(x):
            raise ScenarioError(f"parameter '{key}' must be finite, got {x}", key)
        if x < lo or (x == lo and not lo_inc) or x > hi:
            cond = f"{'>=' if lo_inc else '>'} {lo}" + (f" and <= {hi}" if math.isfinite(hi) else "")
            raise ScenarioError(f"parameter '{key}' = {x} violates range: must be {cond} ({spec.desc})", key)


def validate_dict(raw: dict) -> dict:
    """Return a completed copy of raw (defaults filled, OPTIONAL keys None) or raise ScenarioError."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario file must be a mapping")
    for key, _ in walk(raw):
        if key not in SCHEMA:
            raise ScenarioError(f"unknown parameter '{key}'{did_you_mean(key, SCHEMA)}", key)
    out = copy.deepcopy(raw)
    for key, spec in SCHEMA.items():
        v, present = get_dotted(raw, key)
        if not present or (v is None and spec.default is OPTIONAL):
            if spec.default is REQUIRED:
                raise ScenarioError(f"missing required parameter '{key}' ({spec.desc})", key)
            set_dotted(out, key, None if spec.default is OPTIONAL else copy.deepcopy(spec.default))
            continue
        v = _coerce(key, spec, v)
        _check_range(key, spec, v)
        set_dotted(out, key, v)
    check_conditions(out)
    return out


def dphi_interval(law: str, k_lo: float, k_hi: float, f_min: float, f_max: float) -> tuple[float, float]:
    """[min, max] of Phi'(chi) over k in [k_lo, k_hi] and f = Phi(chi) in [f_min, f_max] for Phi = k chi^p:
    Phi' = p k^(1/p) f^((p-1)/p), increasing in k and f (derivation note D11)."""
    p = {"quadratic": 2.0, "hertz": 1.5, "linear": 1.0}[law]
    return (
        p * k_lo ** (1.0 / p) * f_min ** ((p - 1.0) / p),
        p * k_hi ** (1.0 / p) * f_max ** ((p - 1.0) / p),
    )


def _check_force(d):
    from .force_profile import parse_force_profile  # noqa: PLC0415 - the profile module imports ScenarioError

    f = d["force"]
    profile = parse_force_profile(f["f_d"], "force.f_d")
    f_min, f_max, f0 = f["f_min"], f["f_max"], f["f0"]
    M_lo, M_hi = d["bounds"]["M_lo"], d["bounds"]["M_hi"]
    if not f_min < f_max:
        raise ScenarioError(f"condition f_min < f_max fails: f_min={f_min}, f_max={f_max}", "force.f_min")
    (t_lo, fd_lo), (t_hi, fd_hi) = profile.extrema(0.0, float(d["duration"]))
    if not fd_lo - M_lo[0] > f_min:
        raise ScenarioError(
            f"condition f_d - Mlo_f > f_min fails at t = {t_lo:.6g} s: f_d - Mlo_f = "
            f"{fd_lo - M_lo[0]:.6g} is not "
            f"> f_min = {f_min} (contact loss not excluded; paper Section III-A, derivation note D18)",
            "force.f_d",
        )
    if not fd_hi + M_hi[0] < f_max:
        raise ScenarioError(
            f"condition f_d + Mhi_f < f_max fails at t = {t_hi:.6g} s: f_d + Mhi_f = "
            f"{fd_hi + M_hi[0]:.6g} is not "
            f"< f_max = {f_max} (excessive force not excluded; paper Section III-A)",
            "force.f_d",
        )
    e_f0 = f0 - profile.at(0.0)[0]
    if not -M_lo[0] < e_f0 < M_hi[0]:
        raise ScenarioError(
            f"condition -Mlo_f < e_f(0) < Mhi_f fails: e_f(0) = f0 - f_d(0) = {e_f0:.6g}, bounds "
            f"(-{M_lo[0]}, {M_hi[0]}) (paper eq. (11) at t=0, derivation note D18)",
            "force.f0",
        )


def _check_contact(d):
    c, f = d["contact"], d["force"]
    if c["k_range"] is None and (c["dphi_lo"] is None or c["dphi_hi"] is None):
        raise ScenarioError(
            "contact: give contact.k_range (or both contact.dphi_lo and contact.dphi_hi)", "contact"
        )
    schedule = c["k_schedule"]
    for i, entry in enumerate(schedule):
        ok = (
            isinstance(entry, list)
            and len(entry) == 2
            and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in entry
            )
        )
        if not ok or entry[0] < 0 or entry[1] <= 0:
            raise ScenarioError(
                f"contact.k_schedule[{i}] must be [t >= 0, k > 0], got {entry!r}", "contact.k_schedule"
            )
        if i and entry[0] <= schedule[i - 1][0]:
            raise ScenarioError(
                f"contact.k_schedule times must increase: {schedule[i - 1][0]} then {entry[0]}",
                "contact.k_schedule",
            )
    if c["k_range"] is not None:
        k_lo, k_hi = c["k_range"]
        if not k_lo <= k_hi:
            raise ScenarioError(f"condition k_range lo <= hi fails: {k_lo} > {k_hi}", "contact.k_range")
        lo, hi = dphi_interval(c["law"], k_lo, k_hi, f["f_min"], f["f_max"])
        if c["dphi_lo"] is not None and c["dphi_lo"] > lo:
            raise ScenarioError(
                f"condition dphi_lo <= min Phi' fails: contact.dphi_lo = {c['dphi_lo']} > {lo:.6g} = "
                "min Phi' over "
                f"k in {c['k_range']}, f in [{f['f_min']}, {f['f_max']}]",
                "contact.dphi_lo",
            )
        if c["dphi_hi"] is not None and c["dphi_hi"] < hi:
            raise ScenarioError(
                f"condition dphi_hi >= max Phi' fails: contact.dphi_hi = {c['dphi_hi']} < {hi:.6g} = "
                "max Phi' over "
                f"k in {c['k_range']}, f in [{f['f_min']}, {f['f_max']}]",
                "contact.dphi_hi",
            )
        if not k_lo <= c["k_hat"] <= k_hi:
            raise ScenarioError(
                f"condition k_hat in k_range fails: k_hat = {c['k_hat']}, k_range {c['k_range']}",
                "contact.k_hat",
            )
        if not c["allow_k_outside_range"]:
            for what, k in [("contact.k", c["k"])] + [
                (f"contact.k_schedule at t = {t}", k) for t, k in schedule
            ]:
                if not k_lo <= k <= k_hi:
                    raise ScenarioError(
                        f"condition true k in k_range fails: {what} = {k} outside {c['k_range']} (set "
                        "contact.allow_k_outside_range: true for a robustness study)",
                        "contact.k" if what == "contact.k" else "contact.k_schedule",
                    )
    lo, hi = c["dphi_lo"], c["dphi_hi"]
    if lo is not None and hi is not None and not lo <= hi:
        raise ScenarioError(f"condition dPhi_lo <= dPhi_hi fails: {lo} > {hi}", "contact.dphi_lo")


def check_conditions(d):
    """Cross-key conditions of a type-checked, completed mapping (see module doc)."""
    _check_force(d)
    _check_contact(d)
    dyn = d["dynamic"]
    if dyn["delta_bar"] is None and dyn["disturbance"]["current_max"] is None:
        raise ScenarioError(
            "dynamic: give dynamic.delta_bar, or dynamic.disturbance.current_max to derive it from", "dynamic"
        )
    current_max = dyn["disturbance"]["current_max"]
    if isinstance(current_max, str) and current_max != "auto":
        raise ScenarioError(
            f"parameter 'dynamic.disturbance.current_max' must be a list [3] or 'auto', got {current_max!r}",
            "dynamic.disturbance.current_max",
        )
    omega = d["current"]["omega"]
    if isinstance(omega, list):
        _check_range("current.omega", Key(list, NONNEG, None, "rad/s", 3), omega)
    for key in ("rates.controller_hz", "rates.kinematic_hz"):
        hz = get_dotted(d, key)[0]
        ratio = 1.0 / (hz * d["rates"]["physics_dt"])
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ScenarioError(
                f"condition '{key}' period is a multiple of physics_dt fails (ratio {ratio})", key
            )
    R = np.array(d["trajectory"]["R_d_IE"], float)
    if R.shape != (3, 3) or np.linalg.norm(R.T @ R - np.eye(3)) > 1e-6 or np.linalg.det(R) < 0:
        raise ScenarioError("condition trajectory.R_d_IE is a rotation matrix fails", "trajectory.R_d_IE")
    amp = np.abs(np.array(d["trajectory"]["amplitude"]))
    if np.any(amp > 1.0):  # a reference beyond 1 m leaves the arm's workspace around the contact point
        raise ScenarioError("condition trajectory amplitude <= 1 m fails", "trajectory.amplitude")
    n = np.array(d["contact"]["plane"]["n_s_I"], float)
    if np.linalg.norm(n) < 1e-9:
        raise ScenarioError("condition contact.plane.n_s_I non-zero fails", "contact.plane.n_s_I")
