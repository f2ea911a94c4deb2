"""From a Scenario to the things a run is made of, computed once and held (never written back).

assemble(scenario) -> Assembly: the nominal (controller's) and true (plant's) models, the contact
plane (``p_s_I: auto`` resolved on the nominal model at plant.q_guess), the true contact model, the
initial configuration q0 in contact with f(0) = f0 (solved on the true model, the tool turned by the
scenario's initial.orientation_error), the reference (its in-plane start point is the tip's position at
q0 minus initial.position_error), the initial errors e0, checked strictly inside their bounds (paper
eq. (11) at t = 0), and the per-DOF disturbance bound delta_bar (given, or derived from
dynamic.disturbance; checked to cover the drag of the scenario's own current, derivation note D8).

build_plant(assembly) and build_sensor(scenario) give the simulated plant and F/T sensor; the
simulator node and the headless loop both call them, so both integrate the same plant from the same
state and draw the same noise. The controller side takes only the nominal model, the plane and the
reference from the assembly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_model.actuation import Actuation
from uvms_model.contact import ContactModel
from uvms_model.current import SeaCurrent
from uvms_model.initial import solve_initial_contact
from uvms_model.model import UVMSModel
from uvms_model.model_params import (
    ModelParams,
    ModelParamsError,
    default_params_path,
    load_model_params,
    perturbed_params_path,
)
from uvms_model.plant import Plant
from uvms_model.sensor import NoisyFTSensor

from .design_envelope import design_noise_std, first_force_interval
from .reference import Reference
from .scenario import ControllerProfile, RowSet, Scenario, locate_error, thaw
from .schema import N_DOF, N_JOINTS, ScenarioError
from .task import ERROR_NAMES, Plane, task_errors

DOF_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw", "joint_1", "joint_2", "joint_3", "joint_4")


@dataclass(frozen=True)
class Assembly:
    scenario: Scenario
    model_nominal: UVMSModel  # controller's model (plant.nominal_*)
    model_true: UVMSModel  # simulated plant's model (plant.true_*)
    params_nominal: ModelParams
    params_true: ModelParams
    plane: Plane  # task plane (resolved)
    contact: ContactModel  # true contact (stiffness contact.k)
    q0: np.ndarray  # (11,) initial configuration, read-only
    zeta0: np.ndarray  # (10,) initial generalized velocity (initial.velocity), read-only
    e0: np.ndarray  # (6,) initial task errors (true force), read-only
    reference: Reference
    delta_bar: np.ndarray  # (10,) per-DOF disturbance bound the controller uses, read-only
    dphi_lo: float  # Phi' bounds of the robust rows (given or derived from k_range), N/m
    dphi_hi: float


def model_params(file_key: str, overrides, which: str = "nominal") -> ModelParams:
    """'default' | 'perturbed' | a path, with ModelParams overrides; a file or overrides the model cannot
    be built from is a ScenarioError on plant.<which>_params_file or plant.<which>_overrides."""
    path = {"default": default_params_path(), "perturbed": perturbed_params_path()}.get(file_key, file_key)
    try:
        params = load_model_params(path, overrides=thaw(overrides) or None)
    except ModelParamsError as exc:
        blamed = f"plant.{which}_params_file"
        if overrides:  # the file alone loads: the overrides broke it
            try:
                load_model_params(path)
                blamed = f"plant.{which}_overrides"
            except ModelParamsError:
                pass
        raise ScenarioError(f"parameter '{blamed}': {exc}", blamed) from None
    if params.arm.n_joints != N_JOINTS:  # the model layer takes any n; the scenario's vectors do not yet
        blamed = f"plant.{which}_params_file"
        raise ScenarioError(
            f"parameter '{blamed}': {path}: an arm of {params.arm.n_joints} joints; scenarios, messages and "
            f"nodes support the {N_JOINTS}-joint arm only",
            blamed,
        )
    return params


def resolve_plane(scenario: Scenario, model_nominal: UVMSModel) -> Plane:
    spec = scenario.contact.plane
    if spec.p_s_I is None:  # 'auto': the plane through the tip at plant.q_guess
        p_s_I, _ = model_nominal.forward_kinematics(np.array(scenario.plant.q_guess, float))
    else:
        p_s_I = spec.p_s_I
    return Plane(p_s_I, spec.n_s_I, spec.t1_I, spec.t2_I)


LAW_EXPONENT = {"quadratic": 2.0, "hertz": 1.5, "linear": 1.0}


def check_initial_force_certified(scenario: Scenario, f0: float, chi0: float, f_d0: float) -> None:
    """The robust profile (derivation note D29): the force estimate's first interval, whatever the first
    sample's noise, lies inside the force bounds (f_d(0) - Mlo_f, f_d(0) + Mhi_f), so the initial state is in
    the certified set; raises ScenarioError with the numbers."""
    c = scenario.contact
    if c.k_range is None:
        k_lo = k_hi = float(c.k_hat)
    else:
        k_lo, k_hi = float(c.k_range[0]), float(c.k_range[1])
    n_bar = float(scenario.design.noise_sigmas) * design_noise_std(scenario)
    lo, hi = first_force_interval(f0, chi0, n_bar, k_lo, k_hi, LAW_EXPONENT[c.law.value])
    b_lo, b_hi = f_d0 - float(scenario.M_lo[0]), f_d0 + float(scenario.M_hi[0])
    if not (lo > b_lo and hi < b_hi):
        raise ScenarioError(
            f"condition initial force certified fails: the force estimate can start anywhere in "
            f"[{lo:.3g}, {hi:.3g}] N (f0 = {f0:.3g} N, noise bound {n_bar:.3g} N = design.noise_sigmas x the "
            f"design noise, k_range [{k_lo:g}, {k_hi:g}]), not inside the force bounds ({b_lo:.3g}, "
            f"{b_hi:.3g}) N (derivation note D29): start nearer f_d, narrow k_range, or a quieter sensor",
            "force.f0",
        )


def check_stiffness_steps(scenario: Scenario, reference: Reference) -> None:
    """A scheduled stiffness step multiplies the force at constant deformation by k1 / k0 at once: from
    f = f_d(t) it must stay inside the force bounds (no controller can react within the step); raises
    ScenarioError with the numbers."""
    c = scenario.contact
    k_prev = float(c.k)
    for t, k in c.k_schedule:
        f_d = float(reference.at(float(t)).f_d)
        f_after = f_d * float(k) / k_prev  # Phi = k chi^p: f scales with k at constant chi
        lo, hi = f_d - float(scenario.M_lo[0]), f_d + float(scenario.M_hi[0])
        if not lo < f_after < hi:
            raise ScenarioError(
                f"condition stiffness step keeps f_d inside the force bounds fails at t = {t:g} s: k "
                f"{k_prev:g} -> {float(k):g} turns f = f_d = {f_d:.3g} N into {f_after:.3g} N at once, "
                f"outside ({lo:.3g}, {hi:.3g}) N",
                "contact.k_schedule",
            )
        k_prev = float(k)


def check_initial_errors(scenario: Scenario, e0) -> None:
    """-Mlo_i < e_i(0) < Mhi_i for every i  (paper eq. (11) at t = 0); raises ScenarioError."""
    e0 = np.asarray(e0, float)
    for i, nm in enumerate(ERROR_NAMES):
        if not (-scenario.M_lo[i] < e0[i] < scenario.M_hi[i]):
            raise ScenarioError(
                f"condition -Mlo_{nm} < e_{nm}(0) < Mhi_{nm} fails: e_{nm}(0) = {e0[i]:.6g}, "
                f"bounds (-{scenario.M_lo[i]}, {scenario.M_hi[i]}) (paper eq. (11) at t=0)"
            )


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def rotation_from_vector(phi) -> np.ndarray:
    """exp(S(phi)) (Rodrigues), phi a rotation vector in rad."""
    phi = np.asarray(phi, dtype=float)
    angle = float(np.linalg.norm(phi))
    if angle < 1e-12:
        return np.eye(3)
    k = phi / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def current_peak(scenario: Scenario) -> np.ndarray:
    """Largest |v_current_I| per {I} axis of the scenario's current: |bias| + |amplitude| + 3 gust std."""
    cur = scenario.current
    return np.abs(cur.bias) + np.abs(cur.amplitude) + 3.0 * cur.gusts.std


def disturbance_bound(model: UVMSModel, q0, current_max, model_error: float) -> np.ndarray:
    """Per-DOF bound (10,) of the lumped disturbance at the contact posture q0 for a current of at most
    current_max (3,) m/s per {I} axis: (1 + model_error) |d_i| + model_error |g_i|, with d the nominal
    drag on the vehicle at rest relative to the corners of the current box (the drag is convex in the
    relative speed, so the corners carry the largest magnitudes) and g the nominal restoring term at q0
    (derivation note D8)."""
    q0 = np.asarray(q0, dtype=float)
    zeta = np.zeros(N_DOF)
    drag = np.zeros(N_DOF)
    g = None
    cmax = np.asarray(current_max, dtype=float)
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            for sz in (-1.0, 1.0):
                terms = model.terms(q0, zeta, cmax * np.array([sx, sy, sz]))
                drag = np.maximum(drag, np.abs(terms.d))
                g = terms.g
    return (1.0 + model_error) * drag + model_error * np.abs(g)


def resolve_delta_bar(scenario: Scenario, model_nominal: UVMSModel, q0) -> np.ndarray:
    """dynamic.delta_bar, or the bound derived from dynamic.disturbance; a bound below the drag of the
    scenario's own current (nominal model, no model error) is rejected naming the DOF and both numbers."""
    dyn = scenario.dynamic
    dist = dyn.disturbance
    own = disturbance_bound(model_nominal, q0, current_peak(scenario), 0.0)
    auto = scenario.source.get("dynamic", {}).get("disturbance", {}).get("current_max") == "auto"
    if (
        dyn.delta_bar is None
        and dist.current_max is None
        and not auto
        and scenario.design.current_max is not None
    ):
        # the design envelope (derivation note D30): the box the controller is designed for
        design = scenario.design
        bar = disturbance_bound(model_nominal, q0, design.current_max, design.model_error)
        source = "derived from design"
    elif dyn.delta_bar is None:
        # current_max None is 'auto' (the validator rejects a missing one when delta_bar is missing too)
        cmax = current_peak(scenario) if dist.current_max is None else dist.current_max
        bar = disturbance_bound(model_nominal, q0, cmax, dist.model_error)
        source = "derived from dynamic.disturbance"
    else:
        bar = np.array(dyn.delta_bar, dtype=float)
        source = "dynamic.delta_bar"
    if (
        scenario.row_set is RowSet.ROBUST
    ):  # the robust rows take the measured disturbance, not delta_bar (D30)
        return bar
    for i, name in enumerate(DOF_NAMES):
        if bar[i] < own[i]:
            raise ScenarioError(
                f"condition delta_bar covers the scenario's own current fails for DOF {name}: {source} = "
                f"{bar[i]:.4g} < {own[i]:.4g} (nominal drag at the current's peak "
                f"{current_peak(scenario).tolist()} "
                "m/s)",
                "dynamic.delta_bar" if dyn.delta_bar is not None else "dynamic.disturbance",
            )
    return bar


def assemble(scenario: Scenario) -> Assembly:
    """Models, plane, contact, initial state, reference and disturbance bound of a scenario;
    ScenarioError ('FILE:LINE: ...' when the scenario came from a file) if e(0) is not strictly inside
    its bounds or delta_bar is too small."""
    try:
        return _assemble(scenario)
    except ScenarioError as exc:
        raise locate_error(scenario.path, exc) from None


def _assemble(scenario: Scenario) -> Assembly:
    pc = scenario.plant
    p_nom = model_params(pc.nominal_params_file, pc.nominal_overrides, "nominal")
    p_true = model_params(pc.true_params_file, pc.true_overrides, "true")
    m_nom, m_true = UVMSModel(p_nom), UVMSModel(p_true)
    plane = resolve_plane(scenario, m_nom)
    c = scenario.contact
    schedule = {"k_schedule": c.k_schedule} if c.k_schedule else {}  # piecewise-constant true stiffness
    contact = ContactModel(plane.p_s_I, plane.n_s_I, c.law.value, c.k, friction=c.friction, **schedule)
    ini = scenario.initial
    R_e0 = rotation_from_vector(-np.asarray(ini.orientation_error)) @ scenario.trajectory.R_d_IE
    q0 = solve_initial_contact(m_true, contact, scenario.force.f0, R_e0, np.array(pc.q_guess, float))
    p_e0, R0 = m_true.forward_kinematics(q0)
    reference = Reference.of(scenario, plane.tangential(p_e0) - np.asarray(ini.position_error))
    f0 = contact.force(contact.deformation(p_e0))
    ref0 = reference.at(0.0)
    e0 = task_errors(f0, p_e0, R0, ref0.f_d, ref0.p_d_t, ref0.R_d_IE, plane)
    check_initial_errors(scenario, e0)
    check_stiffness_steps(scenario, reference)
    # the robust profile: the initial state in the certified set (D29), where the run is inside the design
    # (a stiffness outside k_range is a study beyond it: the certificate says so, cycle by cycle)
    if scenario.controller is ControllerProfile.ROBUST and not scenario.k_outside_range:
        p_e0_nom, _ = m_nom.forward_kinematics(q0)
        chi0 = float(np.asarray(plane.n_s_I) @ (np.asarray(p_e0_nom) - np.asarray(plane.p_s_I)))
        check_initial_force_certified(scenario, float(f0), chi0, float(ref0.f_d))
    delta_bar = resolve_delta_bar(scenario, m_nom, q0)
    dphi_lo, dphi_hi = scenario.dphi_bounds()
    return Assembly(
        scenario,
        m_nom,
        m_true,
        p_nom,
        p_true,
        plane,
        contact,
        _readonly(q0),
        _readonly(ini.velocity),
        _readonly(e0),
        reference,
        _readonly(delta_bar),
        float(dphi_lo),
        float(dphi_hi),
    )


def current_model(scenario: Scenario) -> SeaCurrent:
    """The sea current v_current_I(t) of the scenario: bias + amplitude sin(omega t + phase) + gusts."""
    cur = scenario.current
    return SeaCurrent(
        amplitude=cur.amplitude,
        omega=cur.omega,
        phase=cur.phase,
        bias=cur.bias,
        gust_std=cur.gusts.std,
        gust_tau=cur.gusts.tau,
        gust_seed=cur.gusts.seed,
    )


def build_plant(assembly: Assembly) -> Plant:
    """The true plant at q0, at rest, integrating at rates.physics_dt."""
    sc = assembly.scenario
    return Plant(
        assembly.model_true,
        assembly.contact,
        current_model(sc),
        dt=sc.rates.physics_dt,
        q0=np.array(assembly.q0),
        zeta0=np.array(assembly.zeta0),
        actuation=Actuation(assembly.params_true) if sc.plant.actuator_saturation else None,
    )


def build_sensor(scenario: Scenario, noise_rel=None, noise_abs=None, seed=None) -> NoisyFTSensor:
    """The F/T sensor of a scenario (std scaled by the largest f_d of the run, bias from sensor.bias);
    None keeps the scenario's value."""
    s = scenario.sensor
    (_, _), (_, f_d_max) = scenario.force.f_d.extrema(0.0, scenario.duration)
    return NoisyFTSensor(
        s.noise_rel if noise_rel is None else noise_rel,
        s.noise_abs if noise_abs is None else noise_abs,
        scenario.seed if seed is None else seed,
        force_scale=f_d_max,
        bias=s.bias,
    )
