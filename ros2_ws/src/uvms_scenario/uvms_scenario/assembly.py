"""From a Scenario to the things a run is made of, computed once and held (never written back).

assemble(scenario) -> Assembly: the nominal (controller's) and true (plant's) models, the contact
plane (``p_s_I: auto`` resolved on the nominal model at plant.q_guess), the true contact model, the
initial configuration q0 in contact with f(0) = f0 (solved on the true model), the reference (its
in-plane start point is the tip's position at q0) and the initial errors e0, checked strictly inside
their bounds (paper eq. (11) at t = 0).

build_plant(assembly) and build_sensor(scenario) give the simulated plant and F/T sensor; the
simulator node and the headless loop both call them, so both integrate the same plant from the same
state and draw the same noise. The controller side takes only the nominal model, the plane and the
reference from the assembly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvms_model.contact import ContactModel
from uvms_model.current import SinusoidalCurrent
from uvms_model.initial import solve_initial_contact
from uvms_model.model import UVMSModel
from uvms_model.params import ModelParams, default_params_path, load_model_params, perturbed_params_path
from uvms_model.plant import Plant
from uvms_model.sensor import NoisyFTSensor

from .reference import Reference
from .scenario import Scenario, thaw
from .schema import N_DOF, ScenarioError
from .task import ERROR_NAMES, Plane, task_errors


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
    e0: np.ndarray  # (6,) initial task errors (true force), read-only
    reference: Reference


def model_params(file_key: str, overrides) -> ModelParams:
    """'default' | 'perturbed' | a path, with ModelParams overrides."""
    path = {"default": default_params_path(), "perturbed": perturbed_params_path()}.get(file_key, file_key)
    return load_model_params(path, overrides=thaw(overrides) or None)


def resolve_plane(scenario: Scenario, model_nominal: UVMSModel) -> Plane:
    spec = scenario.contact.plane
    if spec.p_s_I is None:  # 'auto': the plane through the tip at plant.q_guess
        p_s_I, _ = model_nominal.forward_kinematics(np.array(scenario.plant.q_guess, float))
    else:
        p_s_I = spec.p_s_I
    return Plane(p_s_I, spec.n_s_I, spec.t1_I, spec.t2_I)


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


def assemble(scenario: Scenario) -> Assembly:
    """Models, plane, contact, initial state and reference of a scenario; ScenarioError if e(0) is
    not strictly inside its bounds."""
    pc = scenario.plant
    p_nom = model_params(pc.nominal_params_file, pc.nominal_overrides)
    p_true = model_params(pc.true_params_file, pc.true_overrides)
    m_nom, m_true = UVMSModel(p_nom), UVMSModel(p_true)
    plane = resolve_plane(scenario, m_nom)
    c = scenario.contact
    contact = ContactModel(plane.p_s_I, plane.n_s_I, c.law.value, c.k, friction=c.friction)
    q0 = solve_initial_contact(
        m_true, contact, scenario.force.f0, scenario.trajectory.R_d_IE, np.array(pc.q_guess, float)
    )
    p_e0, R0 = m_true.forward_kinematics(q0)
    reference = Reference.of(scenario, plane.tangential(p_e0))
    f0 = contact.force(contact.deformation(p_e0))
    ref0 = reference.at(0.0)
    e0 = task_errors(f0, p_e0, R0, ref0.f_d, ref0.p_d_t, ref0.R_d_IE, plane)
    check_initial_errors(scenario, e0)
    return Assembly(
        scenario, m_nom, m_true, p_nom, p_true, plane, contact, _readonly(q0), _readonly(e0), reference
    )


def current_model(scenario: Scenario) -> SinusoidalCurrent:
    """The sea current v_current_I(t) of the scenario (paper Section IV: A sin(omega t))."""
    return SinusoidalCurrent(scenario.current.amplitude, scenario.current.omega)


def build_plant(assembly: Assembly) -> Plant:
    """The true plant at q0, at rest, integrating at rates.physics_dt."""
    sc = assembly.scenario
    return Plant(
        assembly.model_true,
        assembly.contact,
        current_model(sc),
        dt=sc.rates.physics_dt,
        q0=np.array(assembly.q0),
        zeta0=np.zeros(N_DOF),
    )


def build_sensor(scenario: Scenario, noise_rel=None, noise_abs=None, seed=None) -> NoisyFTSensor:
    """The F/T sensor of a scenario (std scaled by f_d); None keeps the scenario's value."""
    s = scenario.sensor
    return NoisyFTSensor(
        s.noise_rel if noise_rel is None else noise_rel,
        s.noise_abs if noise_abs is None else noise_abs,
        scenario.seed if seed is None else seed,
        force_scale=scenario.force.f_d,
    )
