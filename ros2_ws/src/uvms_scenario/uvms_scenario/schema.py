"""How a scenario key is declared and validated, and every condition that the file alone decides.

The keys themselves are declared once, on the typed dataclass fields of uvms_scenario.scenario
(``key_field(desc, default, range=..., length=...)`` below); schema_of() collects them as {dotted key: Key}
(uvms_scenario.scenario.SCHEMA) and validate_against(schema, raw, check_conditions) returns the completed
copy (defaults filled) or raises ScenarioError naming the failed condition and, in ScenarioError.key,
the dotted key it concerns (load_scenario turns that into file:line).

Validated conditions (paper Section III-A, derivation note D18):
  * types, list lengths (a vector's entries are finite numbers), matrix shapes, ranges and choices of
    every key; a section given a value; unknown keys (with a did-you-mean);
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
  * the contact plane's vectors: a non-zero normal, t1 not parallel to it, t2 off the plane of both;
  * the model parameter files: 'default', 'perturbed' or an existing file (their contents are checked
    when uvms_scenario.assembly loads them);
  * the initial errors (with the initial: offsets) strictly inside their bounds: uvms_scenario.assembly,
    once the initial state is solved.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import enum
import math
import os
import typing
from collections.abc import Mapping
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
    """What one scenario key accepts: the YAML type, range or choices, default, description and shape."""

    type: type | tuple  # float, int, bool, str, list, dict, or a tuple of alternatives
    range: tuple | None  # (lo, hi, lo_inclusive) for numbers (each entry of a list); choices for str
    default: object  # a value, REQUIRED or OPTIONAL
    desc: str
    length: int | None = None  # required length of a list (a vector: its entries are finite numbers)
    shape: tuple | None = None  # (rows, cols) of a matrix (a list of lists of finite numbers)
    words: tuple = ()  # the words a (list, str) key accepts besides its list, e.g. ('auto',)
    parse: typing.Callable | None = None  # builds the typed value from the validated one (else: by type)


def key_field(
    desc: str,
    default=REQUIRED,
    *,
    range=None,  # noqa: A002 - the name the Key field has
    length=None,
    shape=None,
    words=(),
    type=None,  # noqa: A002 - the YAML type when it is not the one the annotation implies
    parse=None,
):
    """A scenario key declared on its typed field: ``rho: np.ndarray = key_field("...", length=10)``.

    The YAML type follows from the field's annotation (float, int, bool, str; an enum: str with the
    enum's values as choices; np.ndarray: list; Mapping: dict; tuple: list) unless ``type`` gives it;
    schema_of() collects every field's Key under its dotted attribute path."""
    spec = Key(type, range, default, desc, length, shape, tuple(words), parse)
    return dataclasses.field(metadata={KEY: spec})


KEY = "uvms_scenario.key"  # the field metadata entry that holds a field's Key
_ANNOTATION_TYPES = {
    float: float,
    int: int,
    bool: bool,
    str: str,
    np.ndarray: list,
    Mapping: dict,
    tuple: list,
}


def _yaml_type(hint):
    """The YAML type a field annotation implies (``X | None``: that of X)."""
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if args and len(args) == 1:
        hint = args[0]
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        return str
    if hint in _ANNOTATION_TYPES:
        return _ANNOTATION_TYPES[hint]
    raise TypeError(f"no YAML type for the annotation {hint}; give key_field(type=...)")  # a declaration bug


def _completed(spec: Key, hint) -> Key:
    """A field's Key with the YAML type (from the annotation) and an enum's choices filled in."""
    typ = spec.type if spec.type is not None else _yaml_type(hint)
    rng = spec.range
    if isinstance(hint, type) and issubclass(hint, enum.Enum):
        rng = tuple(m.value for m in hint)
    return dataclasses.replace(spec, type=typ, range=rng)


def schema_of(cls, prefix: str = "") -> dict:
    """{dotted key: Key} of every field of a dataclass tree whose fields are declared with key_field() (nested
    dataclasses are sections); fields without a Key (Scenario.path, .source) are not scenario keys."""
    hints = typing.get_type_hints(cls)
    out = {}
    for fld in dataclasses.fields(cls):
        hint = hints[fld.name]
        if dataclasses.is_dataclass(hint):
            out.update(schema_of(hint, f"{prefix}{fld.name}."))
        elif KEY in fld.metadata:
            out[prefix + fld.name] = _completed(fld.metadata[KEY], hint)
        elif fld.default is dataclasses.MISSING and fld.default_factory is dataclasses.MISSING:
            raise TypeError(f"{cls.__name__}.{fld.name}: a field without default needs key_field(...)")
    return out


def sections_of(schema) -> frozenset:
    """Every dotted section (a key's proper prefix) of a schema."""
    return frozenset(".".join(k.split(".")[:i]) for k in schema for i in range(1, k.count(".") + 1))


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


def walk(d, sections, prefix=""):
    """(dotted key, value) of every leaf of a raw mapping, descending only into the given sections."""
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key in sections:
            yield from walk(v, sections, key + ".")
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


def _check_number(key: str, spec: Key, x, rng) -> None:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ScenarioError(f"parameter '{key}' entries must be numbers, got {x!r}", key)
    if not math.isfinite(x):
        raise ScenarioError(f"parameter '{key}' must be finite, got {x}", key)
    lo, hi, lo_inc = rng
    if x < lo or (x == lo and not lo_inc) or x > hi:
        cond = f"{'>=' if lo_inc else '>'} {lo}" + (f" and <= {hi}" if math.isfinite(hi) else "")
        raise ScenarioError(f"parameter '{key}' = {x} violates range: must be {cond} ({spec.desc})", key)


def _check_range(key: str, spec: Key, v):
    rng = spec.range
    if isinstance(v, str) and spec.words:  # the word of a (list, str) key, e.g. 'auto'
        if v not in spec.words:
            words = " or ".join(repr(w) for w in spec.words)
            raise ScenarioError(
                f"parameter '{key}' must be a list [{spec.length}] or {words}, got {v!r}", key
            )
        return
    if isinstance(v, list) and spec.length is not None and len(v) != spec.length:
        raise ScenarioError(f"parameter '{key}' must have {spec.length} entries, got {len(v)}", key)
    if isinstance(v, list) and spec.shape is not None:
        rows, cols = spec.shape
        if len(v) != rows or any(not isinstance(r, list) or len(r) != cols for r in v):
            raise ScenarioError(
                f"parameter '{key}' must be a {rows}x{cols} matrix ({rows} lists of {cols} numbers), "
                f"got {v!r}",
                key,
            )
        for row in v:
            for x in row:
                _check_number(key, spec, x, ANY)
        return
    if rng is None and not (isinstance(v, list) and spec.length is not None) or isinstance(v, dict):
        return
    if rng is not None and isinstance(rng[0], str):
        if v not in rng:
            raise ScenarioError(
                f"parameter '{key}' = {v!r} must be one of {', '.join(rng)}{did_you_mean(str(v), rng)}", key
            )
        return
    for x in v if isinstance(v, list) else [v]:  # a vector without a range: finite numbers (ANY)
        _check_number(key, spec, x, rng or ANY)


def validate_against(schema, raw, conditions) -> dict:
    """A completed copy of raw (defaults filled, OPTIONAL keys None) checked against ``schema`` ({dotted
    key: Key}) and then by ``conditions(completed)``; ScenarioError naming the first problem."""
    if not isinstance(raw, dict):
        raise ScenarioError("scenario file must be a mapping")
    sections = sections_of(schema)
    raw = _without_empty_sections(raw, sections)
    for key, v in walk(raw, sections):
        if key in sections:  # a section given a value: `dynamic: x`
            inner = sorted({k[len(key) + 1 :].split(".")[0] for k in schema if k.startswith(key + ".")})
            raise ScenarioError(
                f"parameter '{key}' must be a mapping (a section: {', '.join(inner)}), got "
                f"{type(v).__name__} {v!r}",
                key,
            )
        if key not in schema:
            raise ScenarioError(f"unknown parameter '{key}'{did_you_mean(key, schema)}", key)
    out = copy.deepcopy(raw)
    for key, spec in schema.items():
        v, present = get_dotted(raw, key)
        if not present or (v is None and spec.default is OPTIONAL):
            if spec.default is REQUIRED:
                raise ScenarioError(f"missing required parameter '{key}' ({spec.desc})", key)
            set_dotted(out, key, None if spec.default is OPTIONAL else copy.deepcopy(spec.default))
            continue
        v = _coerce(key, spec, v)
        _check_range(key, spec, v)
        set_dotted(out, key, v)
    conditions(out)
    return out


def _without_empty_sections(raw: dict, sections, prefix: str = "") -> dict:
    """raw without the sections given as null (`osqp:` with nothing below it): absent, so defaults apply."""
    out = {}
    for k, v in raw.items():
        dotted = f"{prefix}{k}"
        if dotted in sections and v is None:
            continue
        out[k] = _without_empty_sections(v, sections, dotted + ".") if isinstance(v, dict) else v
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
    try:
        profile = parse_force_profile(f["f_d"], "force.f_d")
    except ScenarioError as exc:  # the profile's own message names the field; the line is force.f_d's
        raise ScenarioError(str(exc), exc.key or "force.f_d") from None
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


def _check_design(d):
    """The robust profile needs its design envelope; the true current stays inside it unless the scenario
    says otherwise (derivation note D30)."""
    design = d["design"]
    robust = d["dynamic"]["row_set"] == "robust" or (
        d["dynamic"]["row_set"] == "auto" and d["controller"] == "robust"
    )
    if robust and design["current_max"] is None:
        raise ScenarioError(
            "design.current_max: the robust controller needs the current box it is designed for (m/s per {I} "
            "axis, e.g. [0.2, 0.2, 0.2]); or controller: paper",
            "design.current_max",
        )
    if design["current_max"] is None or design["allow_outside"]:
        return
    cur = d["current"]
    peak = np.abs(np.asarray(cur["bias"], float)) + np.abs(np.asarray(cur["amplitude"], float))
    peak = peak + 3.0 * np.asarray(cur["gusts"]["std"], float)
    cmax = np.asarray(design["current_max"], float)
    for axis, p_i, c_i in zip("xyz", peak.tolist(), cmax.tolist()):
        if p_i > c_i + 1e-12:
            raise ScenarioError(
                f"condition current inside the design fails on {axis}: peak |bias| + |amplitude| + 3 gust "
                f"std = {p_i:.4g} m/s > design.current_max {c_i:.4g} (set design.allow_outside: true for a "
                "study beyond the design)",
                "design.current_max",
            )


def check_conditions(d):
    """Cross-key conditions of a type-checked, completed mapping (see module doc)."""
    _check_force(d)
    _check_contact(d)
    dyn = d["dynamic"]
    _check_design(d)
    if (
        dyn["delta_bar"] is None
        and dyn["disturbance"]["current_max"] is None
        and d["design"]["current_max"] is None
    ):
        raise ScenarioError(
            "dynamic: give dynamic.delta_bar, or dynamic.disturbance.current_max or design.current_max to "
            "derive it from",
            "dynamic",
        )
    for key in ("rates.controller_hz", "rates.kinematic_hz"):
        hz = get_dotted(d, key)[0]
        ratio = 1.0 / (hz * d["rates"]["physics_dt"])
        if not math.isfinite(ratio) or abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ScenarioError(
                f"condition '{key}' period is a multiple of physics_dt fails (ratio {ratio})", key
            )
    R = np.array(d["trajectory"]["R_d_IE"], float)
    if R.shape != (3, 3) or np.linalg.norm(R.T @ R - np.eye(3)) > 1e-6 or np.linalg.det(R) < 0:
        raise ScenarioError("condition trajectory.R_d_IE is a rotation matrix fails", "trajectory.R_d_IE")
    amp = np.abs(np.array(d["trajectory"]["amplitude"]))
    if np.any(amp > 1.0):  # a reference beyond 1 m leaves the arm's workspace around the contact point
        raise ScenarioError("condition trajectory amplitude <= 1 m fails", "trajectory.amplitude")
    _check_plane(d["contact"]["plane"])
    for which in ("nominal", "true"):
        _check_params_file(f"plant.{which}_params_file", d["plant"][f"{which}_params_file"])


PARAMS_FILE_WORDS = ("default", "perturbed")  # the model parameter files of uvms_model's package data


def _check_params_file(key: str, value: str) -> None:
    """'default', 'perturbed' or the path of an existing file (relative to the working directory)."""
    if value in PARAMS_FILE_WORDS or ("\0" not in value and os.path.isfile(value)):
        return
    raise ScenarioError(
        f"parameter '{key}' = {value!r}: no such file (give 'default', 'perturbed' or the path of a model "
        f"parameter file){did_you_mean(value, PARAMS_FILE_WORDS)}",
        key,
    )


def _check_plane(plane) -> None:
    """The plane's vectors give what uvms_scenario.task.Plane builds: a normal, a tangent t1 off the normal,
    and a t2 that decides the sign of the second tangent n x t1 (the same tolerances as Plane)."""
    n = np.array(plane["n_s_I"], float)
    if np.linalg.norm(n) < 1e-9:
        raise ScenarioError("condition contact.plane.n_s_I non-zero fails", "contact.plane.n_s_I")
    n = n / np.linalg.norm(n)
    t1 = np.array(plane["t1_I"], float)
    t1 = t1 - n * (n @ t1)
    if np.linalg.norm(t1) < 1e-9:
        raise ScenarioError(
            "condition contact.plane.t1_I not parallel to contact.plane.n_s_I fails (nor zero)",
            "contact.plane.t1_I",
        )
    t2 = np.cross(n, t1 / np.linalg.norm(t1))
    if abs(float(t2 @ np.array(plane["t2_I"], float))) < 1e-9:
        raise ScenarioError(
            "condition contact.plane.t2_I has a component along n_s_I x t1_I fails (it decides the sign of "
            "the second tangent)",
            "contact.plane.t2_I",
        )
