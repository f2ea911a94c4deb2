"""Desired normal-force profiles f_d(t) of a scenario file (pure Python/numpy, no ROS).

The scenario key `force.f_d` is either a number (a constant force, N) or a mapping with a `type`:

  constant {value}
      f = value, f_dot = 0. to_source() writes it back as the bare number.
  ramp {start, end, t0, t1}                                       (t1 > t0 >= 0)
      f = start for t <= t0, f = end for t >= t1, and in between
      f = start + (end - start) s(x),  x = (t - t0) / (t1 - t0),  s(x) = 3 x^2 - 2 x^3 (smoothstep),
      so f is C1: f_dot = (end - start) 6 x (1 - x) / (t1 - t0) vanishes at t0 and at t1.
  sine {mean, amplitude, omega, phase}                            (omega >= 0 rad/s, phase rad, default 0)
      f = mean + amplitude sin(omega t + phase), f_dot = amplitude omega cos(omega t + phase).
  steps {times: [t_0, ..., t_{n-1}], values: [v_0, ..., v_{n-1}], smooth: tau}
      n >= 1 entries each, 0 <= t_0 < t_1 < ... < t_{n-1}, tau > 0, t_{i+1} - t_i >= tau for i >= 1.
      Exact semantics:
        * f = v_0 for t <= t_1 (for every t when n = 1). t_0 is the time from which v_0 holds (normally
          0); no earlier value exists, so v_0 is also held before t_0.
        * each t_i (i >= 1) starts a C1 smoothstep transition from v_{i-1} to v_i lasting tau seconds:
          f = v_{i-1} + (v_i - v_{i-1}) s((t - t_i) / tau) for t_i <= t < t_i + tau, so f(t_i) = v_{i-1}
          and f(t_i + tau) = v_i, with f_dot = 0 at both ends of the transition;
        * f = v_i for t_i + tau <= t <= t_{i+1}, and f = v_{n-1} for every t >= t_{n-1} + tau.
      The spacing condition t_{i+1} - t_i >= tau (i >= 1) keeps the transitions from overlapping; t_1 - t_0
      is not constrained (v_0 needs no transition in).

Every profile is a frozen dataclass with
  .type                       ForceProfileType (class attribute)
  .at(t) -> (f_d, f_d_dot)    scalar, plain math (no numpy): meant for the 100-1000 Hz control loop;
                              the derivative is analytic
  .values(t) -> (f, f_dot)    vectorised over an array of times, the same numbers as at() (same formulas)
  .extrema(t_start, t_end) -> ((t_of_min, f_min), (t_of_max, f_max)) over [t_start, t_end], exact: the
                              candidates are the end points, the analytic critical points (sine: where
                              omega t + phase = pi/2 + k pi) and the breakpoints of the monotone pieces
                              (ramp: t0, t1; steps: t_i, t_i + tau); ties go to the earliest time
  .to_source() -> float | dict  the YAML form, so parse_force_profile(p.to_source()) == p

parse_force_profile(value, key="force.f_d") builds a profile from the YAML form; every error is a one-line
uvms_scenario.schema.ScenarioError naming the dotted key (with a did-you-mean suggestion for a misspelt
`type` or field name). Values are forces in N and may be any finite numbers here: positivity against
f_min / f_max is checked by the scenario validation. As in schema.py, a string that spells a decimal number
(PyYAML 1.1 reads `5e-1` as a string) is read as that number.
"""

from __future__ import annotations

import bisect
import difflib
import enum
import math
import numbers
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .schema import ScenarioError


class ForceProfileType(enum.Enum):
    CONSTANT = "constant"
    RAMP = "ramp"
    SINE = "sine"
    STEPS = "steps"


_TYPE_NAMES = tuple(m.value for m in ForceProfileType)
_NUMBER_STR = re.compile(r"[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?")


# ---------------------------------------------------------------------------------------------------------
# validation helpers (every error names the dotted key)


def _fmt(x: float) -> str:
    """A number as written in a file: 5.0 -> '5', 0.25 -> '0.25'."""
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(x) if isinstance(x, float) else str(x)


def _is_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _num(v, key: str) -> float:
    """v as a finite float, or ScenarioError naming key."""
    if isinstance(v, str) and _NUMBER_STR.fullmatch(v.strip()):
        v = float(v)
    if not _is_number(v):
        raise ScenarioError(f"parameter '{key}' must be a number, got {type(v).__name__} {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise ScenarioError(f"parameter '{key}' must be finite (got {x})")
    return x


def _num_list(v, key: str) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)):
        raise ScenarioError(f"parameter '{key}' must be a list of numbers, got {type(v).__name__} {v!r}")
    return tuple(_num(x, f"{key}[{i}]") for i, x in enumerate(v))


def _suggest(word, choices) -> str:
    close = difflib.get_close_matches(str(word), list(choices), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _check_ramp(start: float, end: float, t0: float, t1: float, key: str) -> None:
    if t0 < 0.0:
        raise ScenarioError(f"parameter '{key}.t0' must be >= 0 (got t0={_fmt(t0)})")
    if not t1 > t0:
        raise ScenarioError(f"parameter '{key}.t1' must be > '{key}.t0' (got t0={_fmt(t0)}, t1={_fmt(t1)})")


def _check_sine(mean: float, amplitude: float, omega: float, phase: float, key: str) -> None:
    if omega < 0.0:
        raise ScenarioError(f"parameter '{key}.omega' must be >= 0 rad/s (got omega={_fmt(omega)})")


def _check_steps(times: tuple, values: tuple, smooth: float, key: str) -> None:
    if len(times) < 1:
        raise ScenarioError(f"parameter '{key}.times' must have at least 1 entry (got 0)")
    if len(values) != len(times):
        raise ScenarioError(
            f"parameter '{key}.values' must have as many entries as '{key}.times' "
            f"(got {len(values)} values for {len(times)} times)"
        )
    if times[0] < 0.0:
        raise ScenarioError(f"parameter '{key}.times[0]' must be >= 0 (got {_fmt(times[0])})")
    for i in range(1, len(times)):
        if not times[i] > times[i - 1]:
            raise ScenarioError(
                f"parameter '{key}.times' must be strictly increasing "
                f"(got times[{i - 1}]={_fmt(times[i - 1])}, times[{i}]={_fmt(times[i])})"
            )
    if not smooth > 0.0:
        raise ScenarioError(f"parameter '{key}.smooth' must be > 0 s (got smooth={_fmt(smooth)})")
    for i in range(1, len(times) - 1):
        gap = times[i + 1] - times[i]
        if gap < smooth:
            raise ScenarioError(
                f"parameter '{key}.times' must satisfy times[i+1] - times[i] >= '{key}.smooth' for i >= 1 "
                f"(transitions must not overlap; got times[{i + 1}] - times[{i}] = {_fmt(gap)} "
                f"< smooth={_fmt(smooth)})"
            )


def _pick(candidates) -> tuple[tuple[float, float], tuple[float, float]]:
    """((t_min, f_min), (t_max, f_max)) of (t, f) candidates; ties go to the earliest time."""
    candidates = sorted(candidates, key=lambda c: c[0])
    lo = hi = candidates[0]
    for c in candidates[1:]:
        if c[1] < lo[1]:
            lo = c
        if c[1] > hi[1]:
            hi = c
    return (lo[0], lo[1]), (hi[0], hi[1])


def _interval(t_start: float, t_end: float) -> tuple[float, float]:
    t_start, t_end = float(t_start), float(t_end)
    if not (math.isfinite(t_start) and math.isfinite(t_end)) or t_end < t_start:
        raise ValueError(f"extrema needs finite t_start <= t_end (got {t_start}, {t_end})")
    return t_start, t_end


# ---------------------------------------------------------------------------------------------------------
# the profiles


@dataclass(frozen=True)
class ConstantForce:
    """f = value (N)."""

    type: ClassVar[ForceProfileType] = ForceProfileType.CONSTANT
    value: float

    def __post_init__(self):
        object.__setattr__(self, "value", _num(self.value, "ConstantForce.value"))

    def at(self, t: float) -> tuple[float, float]:
        return self.value, 0.0

    def values(self, t) -> tuple[np.ndarray, np.ndarray]:
        shape = np.shape(t)
        return np.full(shape, self.value), np.zeros(shape)

    def extrema(self, t_start: float, t_end: float) -> tuple[tuple[float, float], tuple[float, float]]:
        t_start, _ = _interval(t_start, t_end)
        return (t_start, self.value), (t_start, self.value)

    def to_source(self) -> float:
        return self.value


@dataclass(frozen=True)
class RampForce:
    """start for t <= t0, end for t >= t1, smoothstep (C1) in between (N, s)."""

    type: ClassVar[ForceProfileType] = ForceProfileType.RAMP
    start: float
    end: float
    t0: float
    t1: float
    _delta: float = field(init=False, repr=False, compare=False)
    _inv: float = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ("start", "end", "t0", "t1"):
            object.__setattr__(self, name, _num(getattr(self, name), f"RampForce.{name}"))
        _check_ramp(self.start, self.end, self.t0, self.t1, "RampForce")
        object.__setattr__(self, "_delta", self.end - self.start)
        object.__setattr__(self, "_inv", 1.0 / (self.t1 - self.t0))

    def at(self, t: float) -> tuple[float, float]:
        if t <= self.t0:
            return self.start, 0.0
        if t >= self.t1:
            return self.end, 0.0
        x = min((t - self.t0) * self._inv, 1.0)
        d = self._delta
        return self.start + d * (x * x * (3.0 - 2.0 * x)), d * (6.0 * x * (1.0 - x)) * self._inv

    def values(self, t) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        x = np.minimum((t - self.t0) * self._inv, 1.0)
        d = self._delta
        f = self.start + d * (x * x * (3.0 - 2.0 * x))
        f_dot = d * (6.0 * x * (1.0 - x)) * self._inv
        before, after = t <= self.t0, t >= self.t1
        f = np.where(before, self.start, np.where(after, self.end, f))
        f_dot = np.where(before | after, 0.0, f_dot)
        return f, f_dot

    def extrema(self, t_start: float, t_end: float) -> tuple[tuple[float, float], tuple[float, float]]:
        t_start, t_end = _interval(t_start, t_end)
        ts = [t_start, t_end] + [b for b in (self.t0, self.t1) if t_start < b < t_end]
        return _pick((t, self.at(t)[0]) for t in ts)

    def to_source(self) -> dict:
        return {"type": self.type.value, "start": self.start, "end": self.end, "t0": self.t0, "t1": self.t1}


@dataclass(frozen=True)
class SineForce:
    """mean + amplitude sin(omega t + phase) (N, rad/s, rad)."""

    type: ClassVar[ForceProfileType] = ForceProfileType.SINE
    mean: float
    amplitude: float
    omega: float
    phase: float = 0.0
    _aw: float = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        for name in ("mean", "amplitude", "omega", "phase"):
            object.__setattr__(self, name, _num(getattr(self, name), f"SineForce.{name}"))
        _check_sine(self.mean, self.amplitude, self.omega, self.phase, "SineForce")
        object.__setattr__(self, "_aw", self.amplitude * self.omega)

    def at(self, t: float) -> tuple[float, float]:
        arg = self.omega * t + self.phase
        return self.mean + self.amplitude * math.sin(arg), self._aw * math.cos(arg)

    def values(self, t) -> tuple[np.ndarray, np.ndarray]:
        arg = self.omega * np.asarray(t, dtype=float) + self.phase
        return self.mean + self.amplitude * np.sin(arg), self._aw * np.cos(arg)

    def _first_crossing(self, theta: float, t_start: float, t_end: float) -> float | None:
        """Earliest t in [t_start, t_end] with omega t + phase = theta + 2 k pi, or None."""
        two_pi = 2.0 * math.pi
        k = math.ceil((self.omega * t_start + self.phase - theta) / two_pi)
        t = (theta + two_pi * k - self.phase) / self.omega
        return t if t_start <= t <= t_end else None

    def extrema(self, t_start: float, t_end: float) -> tuple[tuple[float, float], tuple[float, float]]:
        t_start, t_end = _interval(t_start, t_end)
        candidates = [(t, self.at(t)[0]) for t in (t_start, t_end)]
        if self.omega > 0.0 and self.amplitude != 0.0:
            a = abs(self.amplitude)
            sign = 1.0 if self.amplitude > 0.0 else -1.0
            # f_max = mean + |A| where sin = sign(A), f_min = mean - |A| where sin = -sign(A)
            for theta, f in ((sign * math.pi / 2.0, self.mean + a), (-sign * math.pi / 2.0, self.mean - a)):
                t = self._first_crossing(theta, t_start, t_end)
                if t is not None:
                    candidates.append((t, f))
        return _pick(candidates)

    def to_source(self) -> dict:
        return {
            "type": self.type.value,
            "mean": self.mean,
            "amplitude": self.amplitude,
            "omega": self.omega,
            "phase": self.phase,
        }


class StepLevels(tuple):
    """The step levels of a StepsForce: a tuple of floats (`profile.values[i]`, `len(profile.values)`) that
    is also callable, `profile.values(t) -> (f, f_dot)`, the vectorised evaluation every profile has (the
    API names both the constructor field and the method `values`)."""

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray]:
        return self._evaluate(t)


@dataclass(frozen=True)
class StepsForce:
    """values[0] up to times[1], then at each times[i] a smoothstep of `smooth` s to values[i] (N, s)."""

    type: ClassVar[ForceProfileType] = ForceProfileType.STEPS
    times: tuple
    values: tuple
    smooth: float
    _ends: tuple = field(init=False, repr=False, compare=False)
    _deltas: tuple = field(init=False, repr=False, compare=False)
    _inv: float = field(init=False, repr=False, compare=False)
    _arrays: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        times = _num_list(self.times, "StepsForce.times")
        vals = _num_list(self.values, "StepsForce.values")
        smooth = _num(self.smooth, "StepsForce.smooth")
        _check_steps(times, vals, smooth, "StepsForce")
        object.__setattr__(self, "times", times)
        levels = StepLevels(vals)
        levels._evaluate = self._values
        object.__setattr__(self, "values", levels)
        object.__setattr__(self, "smooth", smooth)
        # transition i (i >= 1) runs over [times[i], ends[i]) from vals[i-1] by deltas[i]; index 0 unused
        ends = tuple(t + smooth for t in times)
        deltas = (0.0,) + tuple(vals[i] - vals[i - 1] for i in range(1, len(vals)))
        object.__setattr__(self, "_ends", ends)
        object.__setattr__(self, "_deltas", deltas)
        object.__setattr__(self, "_inv", 1.0 / smooth)
        arrays = tuple(np.array(a, dtype=float) for a in (times, vals, ends, deltas))
        for a in arrays:
            a.setflags(write=False)
        object.__setattr__(self, "_arrays", arrays)

    def at(self, t: float) -> tuple[float, float]:
        i = bisect.bisect_right(self.times, t) - 1  # last i with times[i] <= t
        if i <= 0:
            return self.values[0], 0.0
        if t >= self._ends[i]:
            return self.values[i], 0.0
        x = min((t - self.times[i]) * self._inv, 1.0)
        d = self._deltas[i]
        return self.values[i - 1] + d * (x * x * (3.0 - 2.0 * x)), d * (6.0 * x * (1.0 - x)) * self._inv

    # `values` is both the field (the levels) and, being a StepLevels, the vectorised evaluation values(t)
    def _values(self, t) -> tuple[np.ndarray, np.ndarray]:
        times, vals, ends, deltas = self._arrays
        t = np.asarray(t, dtype=float)
        n = len(times)
        i = np.searchsorted(times, t, side="right") - 1
        if n == 1:
            return np.full(t.shape, vals[0]), np.zeros(t.shape)
        j = np.clip(i, 1, n - 1)  # the transition that may be running
        x = np.minimum((t - times[j]) * self._inv, 1.0)
        d = deltas[j]
        f_tr = vals[j - 1] + d * (x * x * (3.0 - 2.0 * x))
        f_dot_tr = d * (6.0 * x * (1.0 - x)) * self._inv
        running = (i >= 1) & (t < ends[j])
        f = np.where(running, f_tr, vals[np.maximum(i, 0)])
        return f, np.where(running, f_dot_tr, 0.0)

    def extrema(self, t_start: float, t_end: float) -> tuple[tuple[float, float], tuple[float, float]]:
        t_start, t_end = _interval(t_start, t_end)
        ts = [t_start, t_end]
        for i in range(1, len(self.times)):
            ts += [b for b in (self.times[i], self._ends[i]) if t_start < b < t_end]
        return _pick((t, self.at(t)[0]) for t in ts)

    def to_source(self) -> dict:
        return {
            "type": self.type.value,
            "times": list(self.times),
            "values": list(self.values),
            "smooth": self.smooth,
        }


ForceProfile = ConstantForce | RampForce | SineForce | StepsForce

# type -> (class, required fields, optional fields with defaults)
_FIELDS = {
    ForceProfileType.CONSTANT: (ConstantForce, ("value",), {}),
    ForceProfileType.RAMP: (RampForce, ("start", "end", "t0", "t1"), {}),
    ForceProfileType.SINE: (SineForce, ("mean", "amplitude", "omega"), {"phase": 0.0}),
    ForceProfileType.STEPS: (StepsForce, ("times", "values", "smooth"), {}),
}
_CHECKS = {
    ForceProfileType.RAMP: _check_ramp,
    ForceProfileType.SINE: _check_sine,
    ForceProfileType.STEPS: _check_steps,
}


def parse_force_profile(value, key: str = "force.f_d") -> ForceProfile:
    """The profile of a scenario value: a number -> ConstantForce, a mapping -> by its `type`.

    Raises ScenarioError (one line, naming the dotted key under `key`) for anything else.
    """
    if isinstance(value, (ConstantForce, RampForce, SineForce, StepsForce)):
        return value
    if not isinstance(value, Mapping):
        if _is_number(value) or isinstance(value, str) and _NUMBER_STR.fullmatch(value.strip()):
            return ConstantForce(_num(value, key))
        raise ScenarioError(
            f"parameter '{key}' must be a number (constant force, N) or a mapping with a 'type' "
            f"({', '.join(_TYPE_NAMES)}), got {type(value).__name__} {value!r}"
        )
    if "type" not in value:
        raise ScenarioError(f"missing required parameter '{key}.type' (one of {', '.join(_TYPE_NAMES)})")
    typ = value["type"]
    if isinstance(typ, ForceProfileType):
        typ = typ.value
    if not isinstance(typ, str):
        raise ScenarioError(
            f"parameter '{key}.type' must be a string, one of {', '.join(_TYPE_NAMES)}, "
            f"got {type(typ).__name__} {typ!r}"
        )
    if typ not in _TYPE_NAMES:
        raise ScenarioError(
            f"parameter '{key}.type' = {typ!r} must be one of {', '.join(_TYPE_NAMES)}"
            f"{_suggest(typ, _TYPE_NAMES)}"
        )
    kind = ForceProfileType(typ)
    cls, required, optional = _FIELDS[kind]
    allowed = ("type",) + required + tuple(optional)
    for name in value:
        if name not in allowed:
            raise ScenarioError(f"unknown parameter '{key}.{name}'{_suggest(name, allowed)}")
    args = {}
    for name in required + tuple(optional):
        if name not in value:
            if name in optional:
                args[name] = optional[name]
                continue
            raise ScenarioError(
                f"missing required parameter '{key}.{name}' ({typ} needs {', '.join(required)})"
            )
        if kind is ForceProfileType.STEPS and name in ("times", "values"):
            args[name] = _num_list(value[name], f"{key}.{name}")
        else:
            args[name] = _num(value[name], f"{key}.{name}")
    if kind in _CHECKS:
        _CHECKS[kind](**args, key=key)
    return cls(**args)
