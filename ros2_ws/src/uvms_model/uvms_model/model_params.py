"""Parameter loading and validation for the UVMS plant model.

Typed, frozen dataclasses loaded from YAML (default: package data ``bluerov2_heavy_alpha5.yaml``).
All quantities SI. Stored damping / added mass are positive magnitudes (Fossen derivatives negated).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np
import yaml

_DEFAULT_FILE = "bluerov2_heavy_alpha5.yaml"


class ModelParamsError(ValueError):
    """A model parameter file (with its overrides) that cannot be loaded; the message is one line."""


def _arr(x, shape, name):
    a = np.asarray(x, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: non-finite value")
    a.setflags(write=False)
    return a


def _pos(x, name):
    x = float(x)
    if not (np.isfinite(x) and x > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {x}")
    return x


def _nonneg(a, name):
    if np.any(a < 0.0):
        raise ValueError(f"{name} must be >= 0 (store magnitudes, Fossen derivatives negated), got {a}")
    return a


def _spd(I, name):
    if not np.allclose(I, I.T, atol=1e-12):
        raise ValueError(f"{name}: inertia tensor not symmetric")
    ev = np.linalg.eigvalsh(I)
    if ev.min() <= 0.0:
        raise ValueError(f"{name}: inertia tensor not positive definite (eigenvalues {ev})")
    # triangle inequality of principal moments (physical rigid body)
    e = np.sort(ev)
    if e[0] + e[1] < e[2] * (1.0 - 1e-9):
        raise ValueError(f"{name}: principal moments {e} violate the triangle inequality")
    return I


def _rotation(R, name):
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or abs(np.linalg.det(R) - 1.0) > 1e-6:
        raise ValueError(f"{name}: not a rotation matrix (orthonormal, det +1)")
    return R


@dataclass(frozen=True)
class EnvironmentParams:
    rho: float  # water density, kg/m^3
    g: float  # gravity, m/s^2 (along +z of {I})


@dataclass(frozen=True)
class VehicleParams:
    mass: float  # kg
    volume: float  # displaced volume, m^3
    r_g_B: np.ndarray  # (3,) m
    r_b_B: np.ndarray  # (3,) m
    inertia_B: np.ndarray  # (3,3) kg m^2 about CG, axes of {B}
    added_mass: np.ndarray  # (6,) positive magnitudes
    linear_damping: np.ndarray  # (6,)
    quadratic_damping: np.ndarray  # (6,)


@dataclass(frozen=True)
class ThrusterParams:
    positions_B: np.ndarray  # (8,3) m
    directions_B: np.ndarray  # (8,3) unit
    f_max: float  # N
    f_min: float  # N (negative)


@dataclass(frozen=True)
class BodyParams:
    name: str
    mass: float  # kg
    com: np.ndarray  # (3,) m, body frame
    inertia: np.ndarray  # (3,3) kg m^2 about COM, tensor convention
    volume: float  # m^3
    cob: np.ndarray  # (3,) m
    drag_cd: np.ndarray  # (3,) drag coefficients per body axis
    drag_area: np.ndarray  # (3,) m^2 projected areas per body axis


@dataclass(frozen=True)
class ArmParams:
    mount_p_B: np.ndarray  # (3,)
    mount_R_BA: np.ndarray  # (3,3)
    dh: np.ndarray  # (n+1,4) [d, theta_offset, a, alpha]; n = n_joints
    bodies: tuple  # n+1 BodyParams; body 0 fixed to the vehicle, body k moved by joint k
    link_added_mass_coeff: float
    joint_armature: np.ndarray  # (n,) kg m^2 reflected rotor inertia
    joint_lower: np.ndarray  # (n,)
    joint_upper: np.ndarray  # (n,)
    effort_limit: np.ndarray  # (n,)
    velocity_limit: np.ndarray  # (n,)

    @property
    def n_joints(self) -> int:
        """The number of arm joints: the moving bodies of the file (every per-joint array has this length)."""
        return len(self.bodies) - 1


@dataclass(frozen=True)
class ToolParams:
    tool_length: float  # m, tip beyond the wrist point along the jaw axis
    sensor_offset: float  # m, F/T sensor behind the tip along x_E
    nominal_q_m: np.ndarray  # (n_joints,) rad


@dataclass(frozen=True)
class ModelParams:
    environment: EnvironmentParams
    vehicle: VehicleParams
    thrusters: ThrusterParams
    arm: ArmParams
    tool: ToolParams
    source: str = ""

    @property
    def total_mass(self) -> float:
        return self.vehicle.mass + sum(b.mass for b in self.arm.bodies)

    @property
    def total_volume(self) -> float:
        return self.vehicle.volume + sum(b.volume for b in self.arm.bodies)

    @property
    def net_buoyancy(self) -> float:
        """Buoyancy minus weight of the whole UVMS, N (positive = floats)."""
        e = self.environment
        return e.rho * e.g * self.total_volume - e.g * self.total_mass


def default_params_path() -> str:
    """Absolute path of the default (nominal) parameter file in the package data."""
    return str(resources.files("uvms_model").joinpath("data", _DEFAULT_FILE))


def perturbed_params_path() -> str:
    """Path of the 'true plant' parameter file (nominal + overrides)."""
    return str(resources.files("uvms_model").joinpath("data", "perturbed_plant.yaml"))


def _merge(base: dict, over: Mapping) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            if k not in out:
                raise ValueError(f"override key {k!r} does not exist in the parameter file")
            out[k] = copy.deepcopy(v)
    return out


# yaml.safe_load's loader, with libyaml's C parser where PyYAML has it (the pure-Python parser takes
# ~10 ms per parameter file, read twice per scenario assembly)
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _read(path: str) -> dict:
    with open(path, encoding="utf-8") as fh:
        raw = yaml.load(fh, Loader=_SAFE_LOADER)
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: top level must be a mapping")
    if "base" in raw:
        base_path = raw["base"]
        if not os.path.isabs(base_path):
            base_path = os.path.join(os.path.dirname(os.path.abspath(path)), base_path)
        return _merge(_read(base_path), raw.get("overrides") or {})
    return raw


def _inertia_from6(v, cad, name):
    xx, yy, zz, xy, xz, yz = [float(x) for x in v]
    s = -1.0 if cad else 1.0  # CAD products P_xy = +int xy dm -> tensor I_xy = -P_xy
    I = np.array([[xx, s * xy, s * xz], [s * xy, yy, s * yz], [s * xz, s * yz, zz]])
    return _spd(I, name)


def params_from_dict(raw: Mapping, source: str = "") -> ModelParams:
    """Build and validate ModelParams from a nested dict (same layout as the YAML)."""
    try:
        env = raw["environment"]
        veh = raw["vehicle"]
        thr = raw["thrusters"]
        arm = raw["arm"]
        tool = raw["tool"]
    except KeyError as exc:
        raise ValueError(f"missing top-level section {exc}") from None
    envp = EnvironmentParams(rho=_pos(env["rho"], "environment.rho"), g=_pos(env["g"], "environment.g"))

    Iv = np.diag(_arr(veh["inertia_diag"], (3,), "vehicle.inertia_diag"))
    _spd(Iv, "vehicle.inertia_diag")
    vp = VehicleParams(
        mass=_pos(veh["mass"], "vehicle.mass"),
        volume=_pos(veh["volume"], "vehicle.volume"),
        r_g_B=_arr(veh["r_g_B"], (3,), "vehicle.r_g_B"),
        r_b_B=_arr(veh["r_b_B"], (3,), "vehicle.r_b_B"),
        inertia_B=_arr(Iv, (3, 3), "vehicle.inertia"),
        added_mass=_nonneg(_arr(veh["added_mass"], (6,), "vehicle.added_mass"), "vehicle.added_mass"),
        linear_damping=_nonneg(
            _arr(veh["linear_damping"], (6,), "vehicle.linear_damping"), "vehicle.linear_damping"
        ),
        quadratic_damping=_nonneg(
            _arr(veh["quadratic_damping"], (6,), "vehicle.quadratic_damping"), "vehicle.quadratic_damping"
        ),
    )

    pos = _arr(thr["positions_B"], (8, 3), "thrusters.positions_B")
    dirs = _arr(thr["directions_B"], (8, 3), "thrusters.directions_B")
    nrm = np.linalg.norm(dirs, axis=1)
    if np.any(np.abs(nrm - 1.0) > 1e-6):
        raise ValueError(f"thrusters.directions_B must be unit vectors, norms {nrm}")
    fmax, fmin = float(thr["f_max"]), float(thr["f_min"])
    if not (fmax > 0.0 and fmin < 0.0):
        raise ValueError(f"thrusters: need f_min < 0 < f_max, got f_min={fmin}, f_max={fmax}")
    tp = ThrusterParams(positions_B=pos, directions_B=dirs, f_max=fmax, f_min=fmin)

    cad = bool(arm.get("cad_products", True))
    bodies = []
    for i, b in enumerate(arm["bodies"]):
        nm = f"arm.bodies[{i}]({b.get('name', '?')})"
        bodies.append(
            BodyParams(
                name=str(b.get("name", f"body{i}")),
                mass=_pos(b["mass"], nm + ".mass"),
                com=_arr(b["com"], (3,), nm + ".com"),
                inertia=_arr(_inertia_from6(b["inertia"], cad, nm + ".inertia"), (3, 3), nm + ".inertia"),
                volume=_pos(b["volume"], nm + ".volume"),
                cob=_arr(b["cob"], (3,), nm + ".cob"),
                drag_cd=_nonneg(_arr(b["drag_cd"], (3,), nm + ".drag_cd"), nm + ".drag_cd"),
                drag_area=_nonneg(_arr(b["drag_area"], (3,), nm + ".drag_area"), nm + ".drag_area"),
            )
        )
    if len(bodies) < 2:
        raise ValueError(f"arm.bodies: expected the base and at least one moving body, got {len(bodies)}")
    n = len(bodies) - 1  # the arm's joints: one per moving body, every per-joint array of this length
    lo = _arr(arm["joint_lower"], (n,), "arm.joint_lower")
    hi = _arr(arm["joint_upper"], (n,), "arm.joint_upper")
    if np.any(lo >= hi):
        raise ValueError("arm.joint_lower must be < arm.joint_upper")
    cam = float(arm.get("link_added_mass_coeff", 0.0))
    if cam < 0.0:
        raise ValueError("arm.link_added_mass_coeff must be >= 0")
    ap = ArmParams(
        mount_p_B=_arr(arm["mount_p_B"], (3,), "arm.mount_p_B"),
        mount_R_BA=_rotation(_arr(arm["mount_R_BA"], (3, 3), "arm.mount_R_BA"), "arm.mount_R_BA"),
        dh=_arr(arm["dh"], (n + 1, 4), "arm.dh"),
        bodies=tuple(bodies),
        link_added_mass_coeff=cam,
        joint_armature=_nonneg(
            _arr(arm.get("joint_armature", [0.0] * n), (n,), "arm.joint_armature"), "arm.joint_armature"
        ),
        joint_lower=lo,
        joint_upper=hi,
        effort_limit=_arr(arm["effort_limit"], (n,), "arm.effort_limit"),
        velocity_limit=_arr(arm["velocity_limit"], (n,), "arm.velocity_limit"),
    )
    tl = ToolParams(
        tool_length=_pos(tool["tool_length"], "tool.tool_length"),
        sensor_offset=_pos(tool["sensor_offset"], "tool.sensor_offset"),
        nominal_q_m=_arr(tool["nominal_q_m"], (n,), "tool.nominal_q_m"),
    )
    return ModelParams(environment=envp, vehicle=vp, thrusters=tp, arm=ap, tool=tl, source=source)


def load_model_params(path: str | None = None, overrides: Mapping[str, Any] | None = None) -> ModelParams:
    """Load, merge overrides onto, and validate a parameter file.

    path: YAML file (default: package-data nominal file). A file may contain ``base:`` (relative to itself)
    and ``overrides:`` to derive from another file (see perturbed_plant.yaml).
    overrides: nested dict merged onto the file, e.g. {"vehicle": {"mass": 14.0}}; unknown keys raise.
    Raises ModelParamsError (a ValueError, one line naming the file) for a file that cannot be read or
    parsed and for invalid data (the failed condition, or the missing or malformed field).
    """
    p = path or default_params_path()
    try:
        raw = _read(p)
    except OSError as exc:
        raise ModelParamsError(f"{p}: cannot read ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ModelParamsError(f"{p}: YAML syntax error ({' '.join(str(exc).split())})") from None
    except (ValueError, TypeError) as exc:  # not UTF-8, not a mapping, a bad base: file
        raise ModelParamsError(f"{p}: {' '.join(str(exc).split())}") from None
    try:
        if overrides:
            raw = _merge(raw, overrides)
        return params_from_dict(raw, source=p)
    except (ValueError, KeyError, TypeError, AttributeError, IndexError) as exc:
        # a field missing (KeyError), or of the wrong kind (a number where a section or list belongs)
        what = f"missing field {exc}" if isinstance(exc, KeyError) else " ".join(str(exc).split())
        raise ModelParamsError(f"{p}{' with overrides' if overrides else ''}: {what}") from None
