"""The typed, immutable scenario: what a validated scenario file says, as frozen dataclasses, and the one
declaration of the scenario language.

Every scenario key is declared once, on its field here: ``rho: np.ndarray = key_field("velocity bounds ...",
range=POS, length=N_DOF)`` (uvms_scenario.schema.key_field: description, default, range or, for an enum field,
the enum's values as choices, list length or matrix shape). The dotted key is the attribute path (e.g.
``dynamic.energy_cbf.gamma_d``); SCHEMA ({dotted key: Key}) is collected from these fields, the
validation (uvms_scenario.schema) walks it, and the typed objects are built from the same fields.
To add a key: add the field with its key_field(); nothing else lists the keys.

load_scenario(path_or_name) -> Scenario. Lists become read-only numpy arrays, choices become enums,
mappings become read-only mappings. Nothing derived from a model (the
contact plane of ``p_s_I: auto``, the initial state, the reference's start point) is stored here:
uvms_scenario.assembly computes those once and holds them.

Scenario files are found by explicit path, or by name in this package's installed share directory
(``share/uvms_scenario/scenarios``, through the ament package index).
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import math
import os
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import yaml

from .force_profile import ForceProfile, parse_force_profile
from .schema import (
    ANY,
    KEY,
    N_DOF,
    N_JOINTS,
    N_TASK,
    NONNEG,
    OPTIONAL,
    POS,
    ScenarioError,
    check_conditions,
    dphi_interval,
    key_field,
    schema_of,
    set_dotted,
    validate_against,
)


class ContactLaw(enum.Enum):
    """Phi(chi) = k chi^p (contact.law)."""

    QUADRATIC = "quadratic"
    HERTZ = "hertz"
    LINEAR = "linear"


class TrajectoryShape(enum.Enum):
    """In-plane reference shape (trajectory.type)."""

    HOLD = "hold"
    CIRCLE = "circle"
    FIGURE8 = "figure8"


class ContactWrenchMode(enum.Enum):
    """Which measured wrench the torque layer feeds forward (dynamic.contact_wrench)."""

    NORMAL = "normal"  # f_meas n_s only (frictionless plane model)
    FULL = "full"  # the whole measured wrench


class SlackPolicy(enum.Enum):
    """When the torque QP may use slack on its CBF rows (dynamic.slack_policy, derivation note D24)."""

    PENALTY = "penalty"  # one solve, linear + quadratic slack penalty (slack also where the rows could hold)
    STAGED = "staged"  # rows hard; only if no solution: velocity row relaxed; only then both rows relaxed


class ControllerProfile(enum.Enum):
    """Which controller a scenario runs (controller; derivation note D28): the robust rows with their
    certificate (the default), or the paper's rows with the derivation note's corrections."""

    ROBUST = "robust"  # row set robust, the force estimate, the measured disturbance; certified per cycle
    PAPER = "paper"  # the paper's two rows (Theorem 1) with delta_bar as given (derivation notes D1-D24)


class RowSet(enum.Enum):
    """Which CBF rows the torque QP carries (dynamic.row_set; auto: the controller profile's)."""

    AUTO = "auto"  # robust rows for controller robust, the paper's for controller paper
    PAPER = "paper"  # the paper's two rows: velocity on ||xi||, energy on the soft-min of all barriers
    PRIORITIZED = "prioritized"  # per-group energy rows + sampled-data per-DOF velocity rows, priority
    # slack weights, QP in the inertia metric (derivation note D27)
    ROBUST = "robust"  # tracking-error energy row + sampled velocity rows on the measured disturbance and
    # its rate bound, on a force estimate with a stated bound; certified per cycle (derivation notes D28-D31)


class QPWeighting(enum.Enum):
    """Objective weight W of the torque QP (dynamic.qp_weighting)."""

    INERTIA = "inertia"  # W = diag(1/M_ii) at the first cycle
    IDENTITY = "identity"  # W = I (paper Theorem 1)


@dataclass(frozen=True)
class Rates:
    physics_dt: float = key_field("plant integration step, s", 0.001, range=(0.0, 0.01, False))
    controller_hz: float = key_field("torque (dynamic CBF) layer rate, Hz", 100.0, range=(1.0, 2000.0, True))
    kinematic_hz: float = key_field("kinematic CBF layer rate, Hz", 100.0, range=(1.0, 2000.0, True))


@dataclass(frozen=True)
class PlaneSpec:
    p_s_I: np.ndarray | None = key_field(  # (3,) None = 'auto'
        "[x,y,z] or 'auto' = EE position at plant.q_guess",
        "auto",
        type=(list, str),
        length=3,
        words=("auto",),
    )
    n_s_I: np.ndarray = key_field("inward normal in {I}", [1.0, 0.0, 0.0], length=3)
    t1_I: np.ndarray = key_field("tangent direction of e_y", [0.0, 1.0, 0.0], length=3)
    t2_I: np.ndarray = key_field("tangent direction of e_z", [0.0, 0.0, 1.0], length=3)


@dataclass(frozen=True)
class ContactConfig:
    law: ContactLaw = key_field("force law Phi", "quadratic")
    k: float = key_field("true stiffness (plant), N/m^p", range=POS)
    k_hat: float = key_field("controller's stiffness estimate, N/m^p", range=POS)
    dphi_lo: float | None = key_field(
        "lower bound of Phi'(chi) on the safe set, N/m (paper Section III-A); default derived from k_range",
        OPTIONAL,
        range=POS,
    )
    dphi_hi: float | None = key_field(
        "upper bound of Phi'(chi) on the safe set, N/m (paper Section III-A); default derived from k_range",
        OPTIONAL,
        range=POS,
    )
    k_range: np.ndarray | None = key_field(
        "[lo, hi] interval of the true stiffness the controller is designed for, N/m^p",
        OPTIONAL,
        range=POS,
        length=2,
    )
    k_schedule: tuple = key_field(  # ((t, k), ...)
        "[[t, k], ...]: the true stiffness is k from time t on (a softer or harder patch of wall)", []
    )
    allow_k_outside_range: bool = key_field(
        "accept a true k (or scheduled k) outside k_range (robustness studies)", False
    )
    friction: float = key_field("Coulomb-like friction coefficient of the plant contact", 0.0, range=NONNEG)
    plane: PlaneSpec


@dataclass(frozen=True)
class ForceConfig:
    f0: float = key_field("initial normal force f(0), N", range=POS)
    f_d: ForceProfile = key_field(
        "desired normal force: a number (N, constant) or a profile {type: constant|ramp|sine|steps, ...}",
        type=(float, dict),
        parse=parse_force_profile,
    )
    f_min: float = key_field("lower force limit f_min (paper f*_lo), N", range=POS)
    f_max: float = key_field("upper force limit f_max (paper f*_hi), N", range=POS)


@dataclass(frozen=True)
class Bounds:
    M_lo: np.ndarray = key_field(
        "lower error bounds Mlo for [f,y,z,o1,o2,o3] (paper eq. (11))", range=POS, length=N_TASK
    )
    M_hi: np.ndarray = key_field(
        "upper error bounds Mhi for [f,y,z,o1,o2,o3] (paper eq. (11))", range=POS, length=N_TASK
    )


@dataclass(frozen=True)
class TrajectoryConfig:
    type: TrajectoryShape = key_field("in-plane reference shape", "figure8")
    amplitude: np.ndarray = key_field(
        "in-plane amplitudes along (t1, t2), m", [0.03, 0.02], range=NONNEG, length=2
    )
    period: float = key_field("period of the in-plane reference, s", 40.0, range=POS)
    ramp: float = key_field("smooth start (C1 ramp of the amplitude), s", 5.0, range=NONNEG)
    R_d_IE: np.ndarray = key_field("desired EE orientation", [[1, 0, 0], [0, 1, 0], [0, 0, 1]], shape=(3, 3))


def _omega3(value) -> np.ndarray:
    """current.omega: a scalar or one per axis -> (3,) read-only."""
    arr = np.full(3, float(value)) if isinstance(value, (int, float)) else np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class GustsConfig:
    std: np.ndarray = key_field(
        "stationary std of the Gauss-Markov gusts per {I} axis, m/s", [0.0, 0.0, 0.0], range=NONNEG, length=3
    )
    tau: float = key_field("correlation time of the gusts, s", 10.0, range=POS)
    seed: int = key_field("seed of the gust generator", 0, range=NONNEG)


@dataclass(frozen=True)
class CurrentConfig:
    """v_current_I(t) = bias + amplitude sin(omega t + phase) + gusts(t), per {I} axis."""

    amplitude: np.ndarray = key_field(
        "sea current amplitude per {I} axis, m/s", [0.1, 0.1, 0.1], range=ANY, length=3
    )
    omega: np.ndarray = key_field(  # (3,)
        "angular frequency of the sinusoid, rad/s: scalar or one per {I} axis [3]",
        math.pi / 25.0,
        range=NONNEG,
        length=3,
        type=(float, list),
        parse=_omega3,
    )
    phase: np.ndarray = key_field(
        "phase of the sinusoid per {I} axis, rad", [0.0, 0.0, 0.0], range=ANY, length=3
    )
    bias: np.ndarray = key_field(
        "constant part of the current per {I} axis, m/s", [0.0, 0.0, 0.0], range=ANY, length=3
    )
    gusts: GustsConfig


@dataclass(frozen=True)
class SensorConfig:
    noise_rel: float = key_field(
        "F/T noise std as a fraction of the largest f_d of the run (forces; x lever on torques)",
        0.05,
        range=(0.0, 1.0, True),
    )
    noise_abs: float = key_field("additional absolute F/T noise std, N", 0.0, range=NONNEG)
    bias: np.ndarray = key_field(
        "constant F/T bias [N, N, N, N m, N m, N m] in the sensor frame", [0.0] * 6, range=ANY, length=6
    )


@dataclass(frozen=True)
class JointLimitCBFConfig:
    enabled: bool = key_field("hard joint-limit rows on the arm rates of zeta_r (derivation note D25)", True)
    alpha: float = key_field(
        "joint-limit rows: q_dot >= -alpha (q - q_min), q_dot <= alpha (q_max - q), 1/s", 1.0, range=POS
    )


@dataclass(frozen=True)
class KinematicConfig:
    cbf_enabled: bool = key_field("switch: kinematic CBF (ablation)", True)
    gamma: float = key_field("nominal e_dot_c = -gamma e (paper eq. (12))", range=POS)
    nominal_feedforward: bool = key_field(
        "nominal task velocity includes the reference rates f_d_dot, p_d_dot, omega_d (paper eq. (12)); "
        "false = pure regulator -gamma e (harder variant: tracking lag ~ |p_d_dot|/gamma)",
        True,
    )
    robust_force_channel: bool = key_field(
        "force row of the kinematic filter robust over Phi' in [dphi_lo, dphi_hi] (derivation note "
        "D22); false: the constant-f_d form",
        True,
    )
    alpha: np.ndarray = key_field("class-K gains a_i: alpha_i(b) = a_i b", range=POS, length=N_TASK)
    force_filter_tau: float = key_field("1st-order filter on measured f, s (0: off)", 0.0, range=NONNEG)
    w_vehicle_lin: float = key_field("pseudo-inverse weight, vehicle linear DOFs", 10.0, range=POS)
    w_vehicle_ang: float = key_field("pseudo-inverse weight, vehicle angular DOFs", 20.0, range=POS)
    w_arm: float = key_field("pseudo-inverse weight, arm joints", 1.0, range=POS)
    damping: float = key_field("damping mu^2 of the pseudo-inverse", 0.0001, range=NONNEG)
    k_joint_limit: float = key_field("null-space gain, joint-limit avoidance", 0.05, range=NONNEG)
    k_manip: float = key_field("null-space gain, manipulability gradient", 0.0, range=NONNEG)
    k_level: float = key_field("null-space gain, vehicle roll/pitch levelling", 0.5, range=NONNEG)
    zeta_r_dot_tau: float = key_field("filter time constant of d/dt zeta_r, s", 0.05, range=NONNEG)
    joint_min: np.ndarray = key_field(
        "arm joint lower limits, rad (Reach Alpha 5 SDK)", [0.0] * 4, range=ANY, length=N_JOINTS
    )
    joint_max: np.ndarray = key_field(
        "arm joint upper limits, rad (Reach Alpha 5 SDK)", [6.3, 3.8, 3.5, 6.2], range=ANY, length=N_JOINTS
    )
    joint_limit_cbf: JointLimitCBFConfig
    L_cond_max: float = key_field("guard: damped solve with L if cond(L) exceeds this", 1000.0, range=POS)


@dataclass(frozen=True)
class VelocityCBFConfig:
    enabled: bool = key_field("switch: velocity CBF row", True)
    alpha: float = key_field("alpha_v(b) = a_v b", range=POS)
    margin_cap: float = key_field(
        "row_set prioritized: a velocity row's robust margin is used up to margin_cap x its interval "
        "radius; beyond, the DOF is reported margin-capped (derivation note D27)",
        0.5,
        range=(0.0, 1.0, False),
    )


@dataclass(frozen=True)
class EnergyCBFConfig:
    enabled: bool = key_field("switch: energy CBF row", True)
    alpha: float = key_field("alpha_d(b) = a_d b", range=POS)
    gamma_d: float = key_field("gamma of b_d (paper eq. (30))", range=POS)
    eta: float = key_field(
        "soft-min sharpness (derivation note D10: >= 50)", 50.0, range=(50.0, math.inf, True)
    )


@dataclass(frozen=True)
class RobustRowsConfig:
    """Ablation switches of the robust rows (row set robust), one per part of derivation notes D29-D31."""

    force_estimate: bool = key_field(
        "the force estimate with its stated bound and the bounds tightened by it (D29); false: the raw "
        "measurement, untightened",
        True,
    )
    tracking_energy: bool = key_field(
        "the energy row on the tracking error zeta - zeta_r (D31); false: on zeta (paper eq. (30))", True
    )
    measured_disturbance: bool = key_field(
        "the last period's measured disturbance as the known part and one period's change as the error set "
        "(D30); false: no known part and the design's whole initial set every cycle",
        True,
    )
    delay_compensation: bool = key_field(
        "the free-running graph: measure when each command acts (the plant's AppliedCommand), predict the "
        "state to its application and certify its hold (D32); false: compute as if synchronous",
        True,
    )


@dataclass(frozen=True)
class OSQPConfig:
    eps_abs: float = key_field("OSQP eps_abs (derivation note D17)", 1e-08, range=POS)
    eps_rel: float = key_field("OSQP eps_rel (derivation note D17)", 1e-08, range=POS)
    max_iter: int = key_field("OSQP iteration cap", 10000, range=POS)
    polishing: bool = key_field("OSQP polishing (derivation note D17)", True)
    eps_fast: float = key_field(
        "first-pass OSQP eps_abs = eps_rel (with polishing); re-solved at eps_abs/eps_rel if polishing "
        "fails or a row check fails (derivation note D17)",
        1e-05,
        range=POS,
    )
    check_termination: int = key_field("OSQP check_termination interval (iterations)", 10, range=POS)


@dataclass(frozen=True)
class DisturbanceConfig:
    current_max: np.ndarray | None = key_field(  # (3,); None: 'auto' (the scenario's own peak)
        "largest current speed per {I} axis the disturbance bound covers, m/s; 'auto': the scenario's own "
        "current peak |bias| + |amplitude| + 3 gust std (a controller told this run's current bound)",
        OPTIONAL,
        range=NONNEG,
        length=3,
        type=(list, str),
        words=("auto",),
    )
    model_error: float = key_field(
        "relative model error added to the bound (fraction of drag and restoring terms)",
        0.0,
        range=(0.0, 10.0, True),
    )


@dataclass(frozen=True)
class DisturbanceObserverConfig:
    enabled: bool = key_field(
        "switch: momentum-based disturbance estimate in tau_des and the CBF rows (derivation note D26)", False
    )
    gain: float = key_field("observer bandwidth K_O, 1/s", 2.0, range=POS)
    margin: float = key_field(
        "with the observer on, the robust rows use margin x delta_bar for the estimation error",
        0.5,
        range=(0.0, 1.0, True),
    )


@dataclass(frozen=True)
class DynamicConfig:
    K_v: np.ndarray = key_field("velocity-error gain of tau_des (10,), 1/s", range=POS, length=N_DOF)
    K_i: np.ndarray = key_field(
        "integral gain on the velocity error (10,), 1/s^2", [0.0] * 10, range=NONNEG, length=N_DOF
    )
    sigma_max: float = key_field("clamp of the velocity-error integral (m, rad)", 0.2, range=POS)
    rho: np.ndarray = key_field("velocity bounds rho (10,) (paper eq. (22))", range=POS, length=N_DOF)
    delta_bar: np.ndarray | None = key_field(  # None: derived at assembly
        "per-DOF disturbance bounds |delta_i| (10,); default derived from dynamic.disturbance "
        "(derivation note D8)",
        OPTIONAL,
        range=NONNEG,
        length=N_DOF,
    )
    disturbance: DisturbanceConfig
    disturbance_observer: DisturbanceObserverConfig
    robust: RobustRowsConfig
    velocity_cbf: VelocityCBFConfig
    energy_cbf: EnergyCBFConfig
    slack_weight: float = key_field("quadratic weight of CBF-row slacks", 1.0, range=POS)
    slack_weight_linear: float = key_field(
        "linear (exact-penalty) weight of CBF-row slacks", 1000.0, range=POS
    )
    actuator_limits: bool = key_field("thrust box (via B f) and joint effort rows", True)
    joint_effort_max: float = key_field("joint effort limit, N m", 9.0, range=POS)
    contact_wrench: ContactWrenchMode = key_field("lambda_I used by the torque layer", "normal")
    qp_weighting: QPWeighting = key_field("QP objective weight W (see dynamic_cbf)", "inertia")
    slack_policy: SlackPolicy = key_field(
        "CBF-row slack: 'penalty' (one solve, exact-penalty weights; slack is also bought where the rows "
        "could hold, derivation note D24) or 'staged' (rows hard, slack only when no solution keeps them, "
        "the velocity row relaxed before the energy row)",
        "penalty",
    )
    row_set: RowSet = key_field(
        "torque-QP CBF rows: 'auto' (the controller profile's), 'paper' (velocity row on ||xi||, one energy "
        "row), 'prioritized' (energy rows per task group, sampled-data velocity rows per DOF, relaxed in "
        "priority order; derivation note D27) or 'robust' (tracking-error energy row, velocity rows on the "
        "measured disturbance, force estimate with a bound, certified per cycle; derivation notes D28-D31)",
        "auto",
    )
    slack_priority_weights: np.ndarray = key_field(
        "row_set prioritized: linear slack weights of the [velocity, force, position, orientation] rows "
        "(decreasing: the lowest-priority rows are relaxed first; derivation note D27)",
        [2.0e3, 1.5e3, 1.25e3, 1.0e3],
        range=POS,
        length=4,
    )
    controller_knows_current: bool = key_field("nominal d uses the true current (else 0)", False)
    osqp: OSQPConfig
    residual_tol: float = key_field(
        "max accepted row violation after solve (else fallback)", 1e-06, range=POS
    )


@dataclass(frozen=True)
class PlantConfig:
    q_guess: np.ndarray = key_field(
        "initial configuration guess (11,) for solve_initial_contact", length=N_DOF + 1
    )
    nominal_overrides: Mapping = key_field("ModelParams overrides for the controller's model", {})
    true_overrides: Mapping = key_field("ModelParams overrides for the simulated (true) plant", {})
    nominal_params_file: str = key_field("controller model YAML: 'default', 'perturbed' or a path", "default")
    true_params_file: str = key_field("simulated plant YAML: 'default', 'perturbed' or a path", "perturbed")
    actuator_saturation: bool = key_field(
        "the true plant applies only what its thrusters (allocation within their limits) and joints (effort "
        "limits) can give (derivation note D30); false: the command acts as given",
        True,
    )


@dataclass(frozen=True)
class InitialConfig:
    position_error: np.ndarray = key_field(
        "initial in-plane position error [e_y, e_z], m", [0.0, 0.0], range=ANY, length=2
    )
    orientation_error: np.ndarray = key_field(  # R_IE(0) = exp(-S(phi)) R_d
        "initial tool orientation error, rotation vector in {I}, rad (e_o(0) = sin|phi| phi/|phi|)",
        [0.0, 0.0, 0.0],
        range=ANY,
        length=3,
    )
    velocity: np.ndarray = key_field(
        "initial generalized velocity zeta(0) (10,): body twist, joint rates",
        [0.0] * 10,
        range=ANY,
        length=N_DOF,
    )


@dataclass(frozen=True)
class DesignEnvelope:
    """What the controller is designed for (derivation note D30): the current box and the model error,
    declared once, never the run's true current. The robust rows' disturbance set and the force estimate's
    noise bound come from here; a run whose true current or stiffness leaves it is outside the design."""

    current_max: np.ndarray | None = key_field(
        "largest |v_current| per {I} axis the controller is designed for, m/s (the robust profile needs it)",
        OPTIONAL,
        range=NONNEG,
        length=3,
    )
    current_rate_max: np.ndarray | None = key_field(
        "largest |d v_current / dt| per {I} axis, m/s^2; absent: 0.6 rad/s x current_max",
        OPTIONAL,
        range=NONNEG,
        length=3,
    )
    gust_std: np.ndarray = key_field(
        "standard deviation of the current's Gauss-Markov gusts per {I} axis, m/s",
        [0.0, 0.0, 0.0],
        range=NONNEG,
        length=3,
    )
    gust_tau: float = key_field("the gusts' correlation time, s", 1.0, range=POS)
    model_error: float = key_field(
        "relative error of the nominal drag, added mass and inertia against the true plant (fraction)",
        0.2,
        range=(0.0, 1.0, True),
    )
    restoring_error: np.ndarray = key_field(
        "bound of the nominal restoring forces' error: [N on each vehicle force axis, N m on each vehicle "
        "moment axis]; the arm's restoring torques take model_error",
        [1.0, 0.5],
        range=NONNEG,
        length=2,
    )
    ft_noise_std: float | None = key_field(
        "standard deviation of the F/T sensor's normal-force noise the force estimate is designed for, N; "
        "absent: the scenario's sensor noise (sensor.noise_rel x the largest f_d, sensor.noise_abs)",
        OPTIONAL,
        range=NONNEG,
    )
    noise_sigmas: float = key_field(
        "the noise parts of the stated bounds in standard deviations (Gaussian: 5.7e-7 per sample at 5)",
        5.0,
        range=(1.0, 20.0, True),
    )
    max_delay: float = key_field(
        "largest lag from a state's time to the application of the command computed from it that the "
        "robust rows are designed for (the free-running graph; beyond it a cycle is DELAYED and "
        "uncertified, derivation note D32), s",
        0.05,
        range=(0.0, 1.0, True),
    )
    allow_outside: bool = key_field(
        "allow a true current beyond current_max (a study outside the design; outside_design is recorded)",
        False,
    )


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file. ``source`` is the completed (defaults filled) mapping, read-only."""

    name: str = key_field("scenario name")
    description: str = key_field("free text", "")
    duration: float = key_field("simulated time, s", range=POS)
    seed: int = key_field("RNG seed (sensor noise)", 0, range=NONNEG)
    controller: ControllerProfile = key_field(
        "controller profile: 'robust' (the default: certified rows, derivation note D28) or 'paper' (the "
        "paper's rows with the derivation note's corrections)",
        "robust",
    )
    rates: Rates
    contact: ContactConfig
    force: ForceConfig
    bounds: Bounds
    trajectory: TrajectoryConfig
    current: CurrentConfig
    sensor: SensorConfig
    kinematic: KinematicConfig
    dynamic: DynamicConfig
    plant: PlantConfig
    initial: InitialConfig
    design: DesignEnvelope
    path: str = ""
    source: Mapping = dataclasses.field(default_factory=lambda: types.MappingProxyType({}))

    @property
    def M_lo(self) -> np.ndarray:
        return self.bounds.M_lo

    @property
    def M_hi(self) -> np.ndarray:
        return self.bounds.M_hi

    def dphi_bounds(self) -> tuple[float, float]:
        """[dPhi_lo, dPhi_hi] the controller's robust terms use: given, else derived from contact.k_range,
        the contact law and [f_min, f_max] (derivation note D11)."""
        c, f = self.contact, self.force
        if c.k_range is not None:
            lo, hi = dphi_interval(c.law.value, float(c.k_range[0]), float(c.k_range[1]), f.f_min, f.f_max)
        else:
            lo = hi = None
        return (c.dphi_lo if c.dphi_lo is not None else lo, c.dphi_hi if c.dphi_hi is not None else hi)

    @property
    def row_set(self) -> RowSet:
        """The torque QP's row set: dynamic.row_set, or the controller profile's for 'auto'."""
        rs = self.dynamic.row_set
        if rs is not RowSet.AUTO:
            return rs
        return RowSet.ROBUST if self.controller is ControllerProfile.ROBUST else RowSet.PAPER

    @property
    def current_outside_design(self) -> bool:
        """True when the true current's peak (|bias| + |amplitude| + 3 gust std) exceeds design.current_max
        on an axis (False without a declared current_max)."""
        cmax = self.design.current_max
        if cmax is None:
            return False
        cur = self.current
        peak = np.abs(cur.bias) + np.abs(cur.amplitude) + 3.0 * np.asarray(cur.gusts.std)
        return bool(np.any(peak > np.asarray(cmax) + 1e-12))

    @property
    def outside_design(self) -> bool:
        """The run leaves what the controller is designed for: its current or its stiffness."""
        return self.current_outside_design or self.k_outside_range

    @property
    def k_outside_range(self) -> bool:
        """True when the true stiffness (or a scheduled one) lies outside contact.k_range."""
        c = self.contact
        if c.k_range is None:
            return False
        ks = [c.k] + [k for _, k in c.k_schedule]
        return any(not c.k_range[0] <= k <= c.k_range[1] for k in ks)

    def with_overrides(self, overrides: Mapping[str, object]) -> Scenario:
        """A new, re-validated Scenario with dotted-key overrides, e.g. {'kinematic.gamma': 2.0}."""
        raw = thaw(self.source)
        for key, value in overrides.items():
            set_dotted(raw, key, copy.deepcopy(value))
        return scenario_from_dict(raw, self.path)


# ---------------------------------------------------------------- construction
def _readonly_array(value) -> np.ndarray:
    arr = np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


def freeze(value):
    """Deep read-only copy: dict -> MappingProxyType, list -> tuple."""
    if isinstance(value, Mapping):
        return types.MappingProxyType({k: freeze(v) for k, v in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(freeze(v) for v in value)
    return value


def thaw(value):
    """Inverse of freeze: plain dicts and lists (for YAML output and re-validation)."""
    if isinstance(value, Mapping):
        return {k: thaw(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [thaw(v) for v in value]
    return value


def _build(cls, section: Mapping):
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for fld in dataclasses.fields(cls):
        if fld.name in ("path", "source"):
            continue
        hint, value = hints[fld.name], section[fld.name]
        spec = fld.metadata.get(KEY)
        if spec is not None and spec.parse is not None:
            kwargs[fld.name] = spec.parse(value)
        elif dataclasses.is_dataclass(hint):
            kwargs[fld.name] = _build(hint, value)
        elif isinstance(hint, type) and issubclass(hint, enum.Enum):
            kwargs[fld.name] = hint(value)
        elif hint is np.ndarray or hint == (np.ndarray | None):
            kwargs[fld.name] = None if value is None or isinstance(value, str) else _readonly_array(value)
        elif hint is Mapping or hint is tuple:
            kwargs[fld.name] = freeze(value)
        elif hint in (float, int, bool, str):
            kwargs[fld.name] = hint(value)
        elif hint == (float | None):
            kwargs[fld.name] = None if value is None else float(value)
        else:  # pragma: no cover - a field type this builder does not know is a programming error
            raise TypeError(f"{cls.__name__}.{fld.name}: unsupported field type {hint}")
    return cls(**kwargs)


# Every scenario key, from the declaration above: {dotted key: schema.Key}.
SCHEMA = types.MappingProxyType(schema_of(Scenario))


def validate_dict(raw: dict) -> dict:
    """The completed copy of a raw scenario mapping (defaults filled, OPTIONAL keys None), checked against
    SCHEMA and the conditions of uvms_scenario.schema; ScenarioError naming the first problem."""
    return validate_against(SCHEMA, raw, check_conditions)


def scenario_from_dict(raw: dict, path: str = "") -> Scenario:
    """Validate a raw mapping (SCHEMA, uvms_scenario.schema's conditions) and build the typed Scenario."""
    completed = validate_dict(raw)
    scenario = _build(Scenario, completed)
    return dataclasses.replace(scenario, path=os.fspath(path), source=freeze(completed))


# ---------------------------------------------------------------- files
def scenario_dir() -> str:
    """Installed scenario files: share/uvms_scenario/scenarios (ament package index)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return os.path.join(get_package_share_directory("uvms_scenario"), "scenarios")
    except PackageNotFoundError:
        raise ScenarioError(
            "package uvms_scenario is not installed (ament index); pass a scenario "
            "file path or source ros2_ws/install/setup.bash"
        ) from None


def resolve_scenario_path(path_or_name) -> str:
    """An existing file path as given, else NAME[.yaml] in scenario_dir(); ScenarioError if neither."""
    path = os.fspath(path_or_name)
    if os.path.isfile(path):
        return path
    if os.sep in path or path.endswith((".yaml", ".yml")) and os.path.dirname(path):
        raise ScenarioError(f"scenario file not found: {path}")
    candidate = os.path.join(scenario_dir(), path if path.endswith(".yaml") else path + ".yaml")
    if not os.path.isfile(candidate):
        raise ScenarioError(
            f"scenario file not found: {path} (no such file, and no {os.path.basename(candidate)} "
            f"in {os.path.dirname(candidate)})"
        )
    return candidate


def key_lines(text: str) -> dict:
    """{dotted key: 1-based line} of every mapping key in a YAML text (for error messages)."""
    lines = {}

    def visit(node, prefix):
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = f"{prefix}{k.value}"
                lines[key] = k.start_mark.line + 1
                visit(v, key + ".")

    visit(yaml.compose(text), "")
    return lines


def _line_of(key, lines) -> int | None:
    while key:
        if key in lines:
            return lines[key]
        key = key.rpartition(".")[0]
    return None


def one_line(text: str) -> str:
    """A message on one line: line breaks (e.g. inside a quoted YAML key) written as \\n."""
    return str(text).replace("\r", "\\r").replace("\n", "\\n")


def _located(path: str, exc: ScenarioError, lines) -> ScenarioError:
    line = _line_of(exc.key, lines) if exc.key else None
    where = f"{path}:{line}" if line else path
    return ScenarioError(f"{where}: {one_line(exc)}", exc.key)


def read_text(path: str) -> str:
    """A YAML file's text (UTF-8, universal newlines); ScenarioError 'FILE[:LINE]: ...' if it cannot be
    read or decoded (also used for campaign specs and ROS parameter files)."""
    try:
        with open(path, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ScenarioError(
            f"{path}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
    return text.replace("\r\n", "\n").replace("\r", "\n")  # universal newlines, as open() in text mode


def yaml_syntax_error(path: str, exc: yaml.YAMLError) -> str:
    """'FILE[:LINE]: YAML syntax error (what)' on one line, for any YAML file."""
    mark = getattr(exc, "problem_mark", None)
    where = f"{path}:{mark.line + 1}" if mark is not None else path
    problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
    return f"{where}: YAML syntax error ({problem})"


def locate_error(path: str, exc: ScenarioError) -> ScenarioError:
    """The same error as 'FILE:LINE: message' (the line of exc.key in the file; FILE: alone without it)."""
    if not path or str(exc).startswith(f"{path}:"):
        return exc
    try:
        lines = key_lines(read_text(path)) if exc.key else {}
    except (ScenarioError, yaml.YAMLError):
        lines = {}
    return _located(path, exc, lines)


def load_scenario(path_or_name) -> Scenario:
    """Load and validate a scenario YAML; raises ScenarioError with one line 'FILE:LINE: what is wrong'."""
    path = resolve_scenario_path(path_or_name)
    text = read_text(path)
    try:
        raw = yaml.safe_load(text)
        lines = key_lines(text) if raw else {}
    except yaml.YAMLError as exc:
        raise ScenarioError(yaml_syntax_error(path, exc)) from None
    try:
        return scenario_from_dict(raw, path)
    except ScenarioError as exc:
        raise _located(path, exc, lines) from None
