"""Samples of a campaign and the scenario overrides of each run (pure; numpy RNG only).

Sample ids: sample_id = cell * runs + i, cell the index of the grid cell (cartesian product of the grid
keys in file order), i = 0 .. runs - 1. Every sample draws from its own generator
numpy.random.default_rng([spec.seed, sample_id]): first the sample's scenario seed, then each random key in
file order. A sample's numbers therefore depend only on (seed, sample_id, the vary entries), not on how many
samples the campaign has or which worker draws them.

The sample seed becomes the scenario's `seed` (F/T noise) and `current.gusts.seed` unless `set` gives
them (or `vary` gives the gust seed; `seed` itself cannot be varied). Every pair label of a sample runs
with the same sample seed and values.

A current drawn along the physical limit (law along_limit, uvms_campaign.spec) is drawn here (fraction,
omega, phase, direction: Sample.current) but its amplitude needs the limit along the drawn direction, which
needs the base scenario's assembly: resolve(sample, limit_mps) completes the sample's values; run_overrides
refuses a sample left open.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import types
from collections.abc import Mapping

import numpy as np

from uvms_scenario.scenario import thaw
from uvms_scenario.schema import ScenarioError, did_you_mean

from .spec import CampaignSpec, Distribution, Law

SEED_KEYS = ("seed", "current.gusts.seed")


@dataclasses.dataclass(frozen=True)
class CurrentDraw:
    """A current along a random direction: v_c(t) = fraction x limit(u, omega) sin(omega t + phase) u."""

    fraction: float  # the peak as a fraction of the physical limit along u at omega
    omega: float  # rad/s
    phase: float  # rad
    direction: tuple[float, float, float]  # u, a unit vector in {I}

    @property
    def limit_key(self) -> tuple:
        """What the limit depends on (besides the campaign's assembly): (u, omega)."""
        return (self.direction, self.omega)

    def recorded(self) -> dict:
        return {
            "current.fraction": self.fraction,
            "current.omega": self.omega,
            "current.phase": self.phase,
            "current.direction": self.direction,
        }

    def overrides(self, limit_mps: float) -> dict:
        """The scenario keys of this current for the limit (m/s) along u at omega."""
        a = self.fraction * float(limit_mps)
        return {
            "current.amplitude": [a * c for c in self.direction],
            "current.omega": self.omega,
            "current.phase": [self.phase] * 3,
            "current.bias": [0.0, 0.0, 0.0],
            "current.gusts.std": [0.0, 0.0, 0.0],
        }


@dataclasses.dataclass(frozen=True)
class Sample:
    sample_id: int
    cell: int  # grid cell index (0 without a grid)
    seed: int  # the sample's scenario seed
    draws: Mapping  # dotted key -> recorded draw: a float, a choice index, or a tuple (independent entries)
    values: Mapping  # dotted key -> the value applied to the scenario (draw broadcast, times applied)
    current: CurrentDraw | None = None  # a current along the limit (law along_limit), else None
    limit_mps: float | None = None  # the limit along current.direction (None: not resolved yet)

    @property
    def open(self) -> bool:
        """A current along the limit whose limit is not resolved yet (no values for it)."""
        return self.current is not None and self.limit_mps is None

    @property
    def limit_fraction(self) -> float | None:
        """The current's peak over the physical limit along its own direction (None without one)."""
        return None if self.current is None or self.limit_mps is None else self.current.fraction


def resolve(s: Sample, limit_mps: float) -> Sample:
    """The sample with its current along the limit set from the limit (m/s) along its direction."""
    if s.current is None:
        return s
    values = dict(s.values)
    values.update(s.current.overrides(limit_mps))
    return dataclasses.replace(s, values=types.MappingProxyType(values), limit_mps=float(limit_mps))


def _scalar_draw(d: Distribution, rng: np.random.Generator):
    """(recorded draw, value before broadcasting) of one random entry."""
    if d.law is Law.UNIFORM:
        x = float(rng.uniform(*d.args))
    elif d.law is Law.LOGUNIFORM:
        x = float(math.exp(rng.uniform(math.log(d.args[0]), math.log(d.args[1]))))
    elif d.law is Law.NORMAL:
        x = float(rng.normal(*d.args))
    else:  # CHOICE
        i = int(rng.integers(len(d.args)))
        value = thaw(d.args[i])
        return (float(value) if d.numeric_options else i), value
    if d.clip is not None:
        x = min(max(x, d.clip[0]), d.clip[1])
    return x, x


def _times(value, times):
    if times is None:
        return value
    if isinstance(value, list):
        return [float(v) * float(times) for v in value]
    if isinstance(times, tuple):
        return [float(value) * c for c in times]
    return float(value) * times


def draw_current(d: Distribution, rng: np.random.Generator) -> CurrentDraw:
    """The along_limit draws, in this order: fraction, omega, phase, then u = z / |z|, z ~ N(0, I3)."""
    fraction, omega, phase = (float(_scalar_draw(d.args[f], rng)[1]) for f in ("fraction", "omega", "phase"))
    z = rng.normal(size=3)
    while not np.linalg.norm(z) > 1e-12:  # probability 0; redraw rather than divide by 0
        z = rng.normal(size=3)
    u = z / np.linalg.norm(z)
    return CurrentDraw(fraction, omega, phase, tuple(float(c) for c in u))


def draw(d: Distribution, rng: np.random.Generator) -> tuple[object, object]:
    """(recorded draw, applied value) of a random (non-grid) distribution."""
    if d.size is None:
        rec, value = _scalar_draw(d, rng)
        return rec, _times(value, d.times)
    if d.same:
        rec, value = _scalar_draw(d, rng)
        return rec, _times([copy.deepcopy(value) for _ in range(d.size)], d.times)
    pairs = [_scalar_draw(d, rng) for _ in range(d.size)]
    return tuple(r for r, _ in pairs), _times([v for _, v in pairs], d.times)


def grid_cell(spec: CampaignSpec, cell: int) -> dict:
    """dotted key -> (recorded draw, applied value) of grid cell `cell` (row-major, file order)."""
    grid = spec.grid
    combos = itertools.product(*(range(len(d.args)) for d in grid))
    idx = next(itertools.islice(combos, cell, None))
    out = {}
    for d, i in zip(grid, idx, strict=True):
        value = thaw(d.args[i])
        rec = float(value) if d.numeric_options else i
        if d.size is not None:
            value = [copy.deepcopy(value) for _ in range(d.size)]
        out[d.key] = (rec, _times(value, d.times))
    return out


def sample(spec: CampaignSpec, sample_id: int) -> Sample:
    if not 0 <= sample_id < spec.samples:
        raise IndexError(f"sample {sample_id} outside 0 .. {spec.samples - 1}")
    cell = sample_id // spec.runs
    rng = np.random.default_rng([spec.seed, sample_id])
    seed = int(rng.integers(0, 2**31 - 1))
    drawn = dict(grid_cell(spec, cell)) if spec.grid else {}
    current = None
    for d in spec.random:
        if d.law is Law.ALONG_LIMIT:
            current = draw_current(d, rng)
        else:
            drawn[d.key] = draw(d, rng)
    draws, values = {}, {}
    for d in spec.vary:
        if d.law is Law.ALONG_LIMIT:
            draws.update(current.recorded())
        else:
            draws[d.key], values[d.key] = drawn[d.key]
    return Sample(
        sample_id=sample_id,
        cell=cell,
        seed=seed,
        draws=types.MappingProxyType(draws),
        values=types.MappingProxyType(values),
        current=current,
    )


def samples(spec: CampaignSpec) -> tuple[Sample, ...]:
    return tuple(sample(spec, i) for i in range(spec.samples))


def run_overrides(spec: CampaignSpec, s: Sample, label: str) -> dict:
    """Dotted overrides of one run, in the order they apply: set, the sample seed (unless set or varied),
    the sample's values, the pair's switches. ValueError for a sample whose current along the limit is not
    resolved (sampler.resolve)."""
    if s.open:
        raise ValueError(f"sample {s.sample_id}: its current along the limit needs the limit (resolve it)")
    out = {k: thaw(v) for k, v in spec.set.items()}
    for key in SEED_KEYS:
        if key not in out and key not in s.values:
            out[key] = s.seed
    out.update({k: copy.deepcopy(v) for k, v in s.values.items()})
    out.update({k: thaw(v) for k, v in spec.pairs[label].items()})
    return out


class OverrideError(ValueError):
    """A dotted key that cannot be applied to the scenario (e.g. a key through a number); ``key`` is it."""

    def __init__(self, message: str, key: str = ""):
        super().__init__(message)
        self.key = key


def apply_overrides(source: Mapping, overrides: Mapping) -> dict:
    """A deep copy of a scenario source with dotted overrides applied. `key.N` (N an integer) addresses
    entry N of a list; None deletes the key (its default applies); missing sections are created."""
    out = copy.deepcopy(thaw(source))
    for key, value in overrides.items():
        parts = key.split(".")
        cur = out
        for i, part in enumerate(parts[:-1]):
            nxt = _child(cur, part, key, parts[: i + 1])
            if nxt is None:
                nxt = {}
                cur[part] = nxt
            cur = nxt
        last = parts[-1]
        if isinstance(cur, list):
            j = _index(cur, last, key)
            if value is None:
                raise OverrideError(f"{key}: a list entry cannot be deleted", key)
            cur[j] = copy.deepcopy(value)
        elif isinstance(cur, dict):
            if value is None:
                cur.pop(last, None)
            else:
                cur[last] = copy.deepcopy(value)
        else:
            raise OverrideError(f"{key}: {'.'.join(parts[:-1])!r} is a value, not a section or a list", key)
    return out


def _index(lst: list, part: str, key: str) -> int:
    if not part.lstrip("-").isdigit():
        raise OverrideError(f"{key}: {part!r} addresses a list; use an entry number 0 .. {len(lst) - 1}", key)
    j = int(part)
    if not 0 <= j < len(lst):
        raise OverrideError(f"{key}: entry {j} outside the list of {len(lst)}", key)
    return j


def _child(cur, part: str, key: str, prefix: list):
    if isinstance(cur, list):
        return cur[_index(cur, part, key)]
    if isinstance(cur, dict):
        nxt = cur.get(part)
        if nxt is None or isinstance(nxt, (dict, list)):
            return nxt
    raise OverrideError(f"{key}: {'.'.join(prefix)!r} is a value, not a section or a list", key)


def _related(a: str, b: str) -> bool:
    """One dotted key is the other, or a section or entry of it."""
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


def _owner(spec: CampaignSpec, key: str, labels=()) -> str:
    """The spec entry an override key comes from: 'pair.LABEL', 'vary.KEY' or 'set.KEY' ('set' if none)."""
    for label in labels:
        if any(_related(key, k) for k in spec.pairs[label]):
            return f"pair.{label}"
    for d in spec.vary:
        if _related(key, d.key):
            return f"vary.{d.key}"
    for k in spec.set:
        if _related(key, k):
            return f"set.{k}"
    return "set"


def unknown_key(key: str, schema) -> str | None:
    """None if a dotted override key addresses the scenario: a key, a section, an entry of a list key or a
    field inside a mapping key (`force.f_d.amplitude`, `plant.true_overrides.vehicle.mass`); else why not."""
    parts = key.split(".")
    if any(".".join(parts[:i]) in schema for i in range(1, len(parts) + 1)):
        return None
    if any(k.startswith(key + ".") for k in schema):
        return None  # a section
    return f"{key!r} is not a scenario key{did_you_mean(key, schema)}"


def spec_problem(spec: CampaignSpec, base_source: Mapping, schema, validate) -> tuple[str, str] | None:
    """The first problem of a spec against its base scenario as (spec key, what), or None: a dotted key
    that is not a scenario key, an override that cannot be applied to sample 0, or a `set` value (alone,
    then with each pair's switches) that ``validate`` (a raw scenario mapping -> ScenarioError) rejects.
    The drawn values are not judged: a sample the validator rejects is a result (campaign plan)."""
    entries = [(f"set.{k}", k) for k in spec.set] + [(f"vary.{d.key}", d.key) for d in spec.vary]
    entries += [(f"pair.{label}", k) for label, sw in spec.pairs.items() for k in sw]
    for owner, key in entries:
        problem = unknown_key(key, schema)
        if problem:
            return owner, problem
    first = resolve(sample(spec, 0), 0.0)  # keys only: no limit is computed here (a zero current)
    for label in spec.labels:
        try:
            apply_overrides(base_source, run_overrides(spec, first, label))
        except OverrideError as exc:
            return _owner(spec, exc.key, (label,)), str(exc)
    fixed = {k: thaw(v) for k, v in spec.set.items()}
    for labels in [()] + [(label,) for label in spec.labels]:
        overrides = dict(fixed)
        for label in labels:
            overrides.update({k: thaw(v) for k, v in spec.pairs[label].items()})
        try:
            validate(apply_overrides(base_source, overrides))
        except ScenarioError as exc:
            fallback = f"pair.{labels[0]}" if labels else "set"
            owner = _owner(spec, exc.key, labels) if exc.key else fallback
            return owner, f"the scenario validator rejects it ({' '.join(str(exc).split())})"
    return None
