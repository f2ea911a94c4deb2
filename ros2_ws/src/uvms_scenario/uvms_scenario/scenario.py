"""The typed, immutable scenario: what a validated scenario file says, as frozen dataclasses.

load_scenario(path_or_name) -> Scenario. Every key of uvms_scenario.schema.SCHEMA is one field here
(dotted key = attribute path, e.g. ``dynamic.energy_cbf.gamma_d``); lists become read-only numpy
arrays, choices become enums, mappings become read-only mappings. Nothing derived from a model (the
contact plane of ``p_s_I: auto``, the initial state, the reference's start point) is stored here:
uvms_scenario.assembly computes those once and holds them.

Scenario files are found by explicit path, or by name in this package's installed share directory
(``share/uvms_scenario/scenarios``, through the ament package index).
"""

from __future__ import annotations

import copy
import dataclasses
import enum
import os
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import yaml

from .force_profile import ForceProfile, parse_force_profile
from .schema import SCHEMA, ScenarioError, dphi_interval, set_dotted, validate_dict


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


class RowSet(enum.Enum):
    """Which CBF rows the torque QP carries (dynamic.row_set)."""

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
    physics_dt: float  # plant integration step, s
    controller_hz: float  # torque layer rate, Hz
    kinematic_hz: float  # kinematic layer rate, Hz


@dataclass(frozen=True)
class PlaneSpec:
    p_s_I: np.ndarray | None  # (3,) point on the plane in {I}; None = 'auto' (EE at plant.q_guess)
    n_s_I: np.ndarray  # (3,) inward normal in {I}
    t1_I: np.ndarray  # (3,) tangent direction of e_y
    t2_I: np.ndarray  # (3,) tangent direction of e_z


@dataclass(frozen=True)
class ContactConfig:
    law: ContactLaw
    k: float  # true stiffness (plant), N/m^p
    k_hat: float  # controller's estimate, N/m^p
    dphi_lo: float | None  # given lower bound of Phi'(chi) on the safe set, N/m (None: derived)
    dphi_hi: float | None  # given upper bound, N/m (None: derived)
    k_range: np.ndarray | None  # (2,) [lo, hi] true stiffness the controller is designed for
    k_schedule: tuple  # ((t, k), ...): the true stiffness is k from t on
    allow_k_outside_range: bool
    friction: float
    plane: PlaneSpec


@dataclass(frozen=True)
class ForceConfig:
    f0: float  # initial normal force, N
    f_d: ForceProfile = dataclasses.field(metadata={"parse": parse_force_profile})  # f_d(t), N
    f_min: float  # lower force limit, N
    f_max: float  # upper force limit, N


@dataclass(frozen=True)
class Bounds:
    M_lo: np.ndarray  # (6,) lower error bounds: -M_lo < e
    M_hi: np.ndarray  # (6,) upper error bounds: e < M_hi


@dataclass(frozen=True)
class TrajectoryConfig:
    type: TrajectoryShape
    amplitude: np.ndarray  # (2,) m along (t1, t2)
    period: float  # s
    ramp: float  # s
    R_d_IE: np.ndarray  # (3, 3) desired end-effector orientation


def _omega3(value) -> np.ndarray:
    """current.omega: a scalar or one per axis -> (3,) read-only."""
    arr = np.full(3, float(value)) if isinstance(value, (int, float)) else np.array(value, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class GustsConfig:
    std: np.ndarray  # (3,) stationary std per {I} axis, m/s
    tau: float  # correlation time, s
    seed: int


@dataclass(frozen=True)
class CurrentConfig:
    """v_current_I(t) = bias + amplitude sin(omega t + phase) + gusts(t), per {I} axis."""

    amplitude: np.ndarray  # (3,) m/s
    omega: np.ndarray = dataclasses.field(metadata={"parse": _omega3})  # (3,) rad/s
    phase: np.ndarray  # (3,) rad
    bias: np.ndarray  # (3,) m/s
    gusts: GustsConfig


@dataclass(frozen=True)
class SensorConfig:
    noise_rel: float  # F/T noise std as a fraction of the largest f_d of the run
    noise_abs: float  # additional absolute std, N (N m on torques)
    bias: np.ndarray  # (6,) constant bias in {S}, [N; N m]


@dataclass(frozen=True)
class JointLimitCBFConfig:
    enabled: bool  # hard joint-limit rows on zeta_r (derivation note D25)
    alpha: float  # 1/s: q_dot >= -alpha (q - q_min), q_dot <= alpha (q_max - q)


@dataclass(frozen=True)
class KinematicConfig:
    cbf_enabled: bool
    gamma: float
    nominal_feedforward: bool
    robust_force_channel: bool
    alpha: np.ndarray  # (6,)
    force_filter_tau: float
    w_vehicle_lin: float
    w_vehicle_ang: float
    w_arm: float
    damping: float
    k_joint_limit: float
    k_manip: float
    k_level: float
    zeta_r_dot_tau: float
    joint_min: np.ndarray  # (4,) rad
    joint_max: np.ndarray  # (4,) rad
    joint_limit_cbf: JointLimitCBFConfig
    L_cond_max: float


@dataclass(frozen=True)
class VelocityCBFConfig:
    enabled: bool
    alpha: float
    margin_cap: float  # prioritized rows: robust margin used up to margin_cap x the interval (D27)


@dataclass(frozen=True)
class EnergyCBFConfig:
    enabled: bool
    alpha: float
    gamma_d: float
    eta: float


@dataclass(frozen=True)
class OSQPConfig:
    eps_abs: float
    eps_rel: float
    max_iter: int
    polishing: bool
    eps_fast: float
    check_termination: int


@dataclass(frozen=True)
class DisturbanceConfig:
    current_max: np.ndarray | None  # (3,) m/s per {I} axis the derived bound covers; None: 'auto' (own peak)
    model_error: float  # relative model error added to the bound


@dataclass(frozen=True)
class DisturbanceObserverConfig:
    enabled: bool  # momentum-based estimate of delta in tau_des and the rows (derivation note D26)
    gain: float  # observer bandwidth K_O, 1/s
    margin: float  # fraction of delta_bar the robust rows keep for the estimation error


@dataclass(frozen=True)
class DynamicConfig:
    K_v: np.ndarray  # (10,) 1/s
    K_i: np.ndarray  # (10,) 1/s^2
    sigma_max: float
    rho: np.ndarray  # (10,)
    delta_bar: np.ndarray | None  # (10,) per-DOF disturbance bounds (None: derived at assembly)
    disturbance: DisturbanceConfig
    disturbance_observer: DisturbanceObserverConfig
    velocity_cbf: VelocityCBFConfig
    energy_cbf: EnergyCBFConfig
    slack_weight: float
    slack_weight_linear: float
    actuator_limits: bool
    joint_effort_max: float  # N m
    contact_wrench: ContactWrenchMode
    qp_weighting: QPWeighting
    slack_policy: SlackPolicy
    row_set: RowSet
    slack_priority_weights: np.ndarray  # (4,) linear slack weights [velocity, force, position, orientation]
    controller_knows_current: bool
    osqp: OSQPConfig
    residual_tol: float


@dataclass(frozen=True)
class PlantConfig:
    q_guess: np.ndarray  # (11,)
    nominal_overrides: Mapping
    true_overrides: Mapping
    nominal_params_file: str  # 'default', 'perturbed' or a path
    true_params_file: str


@dataclass(frozen=True)
class InitialConfig:
    position_error: np.ndarray  # (2,) [e_y, e_z](0), m
    orientation_error: np.ndarray  # (3,) rotation vector phi in {I}, rad: R_IE(0) = exp(-S(phi)) R_d
    velocity: np.ndarray  # (10,) zeta(0)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario file. ``source`` is the completed (defaults filled) mapping, read-only."""

    name: str
    description: str
    duration: float
    seed: int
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
        if "parse" in fld.metadata:
            kwargs[fld.name] = fld.metadata["parse"](value)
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


def scenario_from_dict(raw: dict, path: str = "") -> Scenario:
    """Validate a raw mapping (uvms_scenario.schema) and build the typed Scenario."""
    completed = validate_dict(raw)
    scenario = _build(Scenario, completed)
    return dataclasses.replace(scenario, path=os.fspath(path), source=freeze(completed))


def field_paths(cls=Scenario, prefix="") -> list[str]:
    """Dotted attribute paths of every leaf field (the SCHEMA keys, by construction)."""
    hints = typing.get_type_hints(cls)
    out = []
    for fld in dataclasses.fields(cls):
        if fld.name in ("path", "source"):
            continue
        if dataclasses.is_dataclass(hints[fld.name]):
            out += field_paths(hints[fld.name], f"{prefix}{fld.name}.")
        else:
            out.append(prefix + fld.name)
    return out


assert sorted(field_paths()) == sorted(SCHEMA), "Scenario dataclasses and SCHEMA disagree"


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


def locate_error(path: str, exc: ScenarioError) -> ScenarioError:
    """The same error as 'FILE:LINE: message' (the line of exc.key in the file; FILE: alone without it)."""
    if not path or str(exc).startswith(f"{path}:"):
        return exc
    try:
        with open(path) as fh:
            line = _line_of(exc.key, key_lines(fh.read())) if exc.key else None
    except (OSError, yaml.YAMLError):
        line = None
    return ScenarioError(f"{path}:{line}: {exc}" if line else f"{path}: {exc}", exc.key)


def load_scenario(path_or_name) -> Scenario:
    """Load and validate a scenario YAML; raises ScenarioError with one line 'FILE:LINE: what is wrong'."""
    path = resolve_scenario_path(path_or_name)
    try:
        with open(path) as fh:
            text = fh.read()
        raw = yaml.safe_load(text)
        lines = key_lines(text) if raw else {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else path
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise ScenarioError(f"{where}: YAML syntax error ({problem})") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        return scenario_from_dict(raw, path)
    except ScenarioError as exc:
        line = _line_of(exc.key, lines) if exc.key else None
        raise ScenarioError(f"{path}:{line}: {exc}" if line else f"{path}: {exc}", exc.key) from None
