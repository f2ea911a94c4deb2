"""Campaign spec: a YAML file that names a base scenario, fixed overrides, distributions and pairs.

    base: ../ros2_ws/src/uvms_scenario/scenarios/paper.yaml   # scenario file, relative to the spec
    runs: 1000            # random samples (per grid cell when a grid is present)
    seed: 1
    set: {duration: 60.0} # fixed overrides of dotted scenario keys (null: drop the key -> its default)
    vary:                 # dotted scenario key -> distribution
      current.amplitude: {uniform: [0.0, 0.4], size: 3, same: true}
      contact.k: {loguniform: [0.5, 2.0], times: 270.0}       # the draw times a constant (or a list)
      sensor.noise_rel: {normal: [0.05, 0.02], clip: [0.0, 0.1]}
      force.f_d: {choice: [1.0, {type: sine, mean: 1.1, amplitude: 0.15, omega: 0.3}]}
      trajectory.period: {grid: [20.0, 40.0]}                 # grid keys form a cartesian product
    pair:                 # label -> switch set, run on the same sample and seed
      cbf: {}
      off: {kinematic_cbf: false, velocity_cbf: false, energy_cbf: false}
    twins: {every: 10, labels: [cbf]}   # optional: the samples `campaign twins` also runs through the graph

A key is any dotted scenario key; `key.N` addresses entry N of a list. Distributions: exactly one of
uniform [lo, hi], loguniform [lo, hi] (0 < lo), normal [mean, std] (optional clip [lo, hi]), choice [values]
(any YAML values), grid [values]; modifiers: size N (a list of N entries; same: true broadcasts one draw,
else N independent draws), times C (the value applied is draw * C, C a number or a list, e.g. a model-error
factor times the parameter file's values); the draw (before `times`) is what the campaign records.
A current along the physical limit (a derived law, on the key `current` alone):

    vary:
      current:
        along_limit:
          fraction: {uniform: [0.0, 1.2]}    # A / limit(u, omega): the peak as a fraction of the limit
          omega: {uniform: [0.1, 0.6]}       # rad/s
          phase: {uniform: [0.0, 6.283185307179586]}   # rad (this is the default)
          direction: sphere                  # u uniform on the unit sphere (the only choice, the default)

draws, in this order from the sample's generator, fraction, omega, phase (each a scalar uniform,
loguniform, normal with clip, or numeric choice; fraction and omega >= 0) and u = z / |z|, z ~ N(0, I3),
and sets the true current to v_c(t) = A sin(omega t + phase) u: current.amplitude = A u (per {I} axis),
current.omega = omega, current.phase = [phase] x 3, current.bias = 0, current.gusts.std = 0, with
A = fraction x limit(u, omega), limit = uvms_scenario.physical_limit.limit_amplitude on the assembly of the
base scenario with the spec's `set` applied (the limit along u itself, not the diagonal figure; D23). The
limit needs that assembly, so the sampler leaves it open (Sample.current) and the runner resolves it
(uvms_campaign.current_limit, once per (u, omega), kept in the store). The full sphere, not a half: the
physics is not symmetric in u (heave, surge), but A sin(wt + phi)(-u) = A sin(wt + phi + pi) u, so with a
uniform phase the half-sphere would draw the same currents; the sphere needs no folding. Recorded draws:
current.fraction, current.omega, current.phase, current.direction ([ux, uy, uz]); no other set, vary or
pair entry may touch current.* then (one line error).

A pair entry is a switch name of uvms_cbf_control.core (kinematic_cbf, velocity_cbf, energy_cbf,
actuator_limits: written as their scenario keys) or any dotted scenario key.

Pure: load_campaign_spec() parses and validates the file (CampaignError: one line 'FILE:LINE: what'),
nothing runs. The spec is immutable (CampaignSpec); its canonical JSON and hash identify a campaign.

Graph twins (optional `twins:`): every: N (>= 1) and offset (0 .. N - 1, default 0) choose the samples
with sample_id % N == offset; labels (default: every pair label) the runs of those samples that
`campaign twins DIR` also runs through the node graph in lockstep (uvms_campaign.twins); duration (s,
default: the run's own) the graph run's length.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math
import os
import re
import sys
import types
from collections.abc import Mapping

import yaml

from uvms_cbf_control.switches import SWITCH_TABLE
from uvms_scenario.scenario import read_text, yaml_syntax_error
from uvms_scenario.schema import ScenarioError

# Pair switch name -> the scenario key it stands for (uvms_cbf_control.switches): a campaign run is then its
# scenario alone, and `campaign repro` writes a file that replays it exactly.
SWITCH_KEYS = types.MappingProxyType({s.name: s.scenario_key for s in SWITCH_TABLE})
TOP_KEYS = ("base", "runs", "seed", "set", "vary", "pair", "twins")
MODIFIERS = ("size", "same", "clip", "times")


class SpecLoader(yaml.SafeLoader):
    """YAML 1.2 booleans: only true/false are booleans, so a pair label `off` (or `on`, `yes`, `no`)
    stays the word it is (PyYAML's YAML 1.1 reads `off:` as False)."""


SpecLoader.yaml_implicit_resolvers = {
    ch: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for ch, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
SpecLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)


class CampaignError(ValueError):
    """A spec that cannot be run; the message is one line."""


class Law(enum.Enum):
    UNIFORM = "uniform"
    LOGUNIFORM = "loguniform"
    NORMAL = "normal"
    CHOICE = "choice"
    GRID = "grid"
    ALONG_LIMIT = "along_limit"  # derived: a current along a random direction, a fraction of the limit


ALONG_LIMIT_KEY = "current"  # the section along_limit writes
ALONG_LIMIT_FIELDS = ("fraction", "omega", "phase", "direction")
ALONG_LIMIT_LAWS = (Law.UNIFORM, Law.LOGUNIFORM, Law.NORMAL, Law.CHOICE)
DIRECTIONS = ("sphere",)
# the scenario keys along_limit sets (recorded draws: current.fraction, .omega, .phase, .direction)
ALONG_LIMIT_WRITES = (
    "current.amplitude",
    "current.omega",
    "current.phase",
    "current.bias",
    "current.gusts.std",
)
ALONG_LIMIT_RECORDED = tuple(f"{ALONG_LIMIT_KEY}.{f}" for f in ALONG_LIMIT_FIELDS)
TWO_PI = 2.0 * math.pi


@dataclasses.dataclass(frozen=True)
class Distribution:
    key: str  # dotted scenario key
    law: Law
    args: tuple  # (lo, hi) | (mean, std) | choice/grid values (frozen)
    size: int | None = None  # None: a scalar; N: a list of N entries
    same: bool = False  # one draw broadcast to the N entries
    clip: tuple[float, float] | None = None
    times: object = None  # a float or a tuple of floats, or None

    @property
    def numeric_options(self) -> bool:
        """choice/grid values are all numbers (then the draw is the value, else its index)."""
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.args)

    @property
    def recorded_keys(self) -> tuple[str, ...]:
        """The keys this entry's draws are recorded under (its key; along_limit: current.fraction ...)."""
        return ALONG_LIMIT_RECORDED if self.law is Law.ALONG_LIMIT else (self.key,)

    def canonical(self) -> dict:
        if self.law is Law.ALONG_LIMIT:
            args = {f: (v.canonical() if isinstance(v, Distribution) else v) for f, v in self.args.items()}
        else:
            args = _plain(self.args)
        return {
            "key": self.key,
            "law": self.law.value,
            "args": args,
            "size": self.size,
            "same": self.same,
            "clip": _plain(self.clip),
            "times": _plain(self.times),
        }


@dataclasses.dataclass(frozen=True)
class TwinSpec:
    """The samples whose runs `campaign twins` also runs through the node graph (sample_id % every ==
    offset), the labels (all when empty) and the graph run's duration (None: the run's own)."""

    every: int
    offset: int = 0
    labels: tuple[str, ...] = ()
    duration: float | None = None

    def chosen(self, sample_id: int) -> bool:
        return sample_id % self.every == self.offset

    def canonical(self) -> dict:
        return {
            "every": self.every,
            "offset": self.offset,
            "labels": list(self.labels),
            "duration": self.duration,
        }


@dataclasses.dataclass(frozen=True)
class CampaignSpec:
    path: str  # absolute path of the spec file
    base: str  # absolute path of the base scenario file
    runs: int
    seed: int
    set: Mapping  # dotted key -> value (frozen; None drops the key)
    vary: tuple[Distribution, ...]  # in file order
    pairs: Mapping  # label -> {dotted scenario key: value} (frozen)
    twins: TwinSpec | None = None

    @property
    def along_limit(self) -> Distribution | None:
        """The along_limit entry (a current drawn along the physical limit), or None."""
        return next((d for d in self.vary if d.law is Law.ALONG_LIMIT), None)

    @property
    def recorded_keys(self) -> tuple[str, ...]:
        """The keys of a sample's recorded draws, in file order (a store column each)."""
        return tuple(k for d in self.vary for k in d.recorded_keys)

    @property
    def random(self) -> tuple[Distribution, ...]:
        return tuple(d for d in self.vary if d.law is not Law.GRID)

    @property
    def grid(self) -> tuple[Distribution, ...]:
        return tuple(d for d in self.vary if d.law is Law.GRID)

    @property
    def cells(self) -> int:
        return math.prod(len(d.args) for d in self.grid)

    @property
    def samples(self) -> int:
        return self.runs * self.cells

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(self.pairs)

    def canonical(self) -> dict:
        """JSON-able form (what the store keeps); equal specs give equal canonical forms. `twins` only when
        given (a spec without it keeps the digest it had before twins existed)."""
        out = {
            "base": self.base,
            "runs": self.runs,
            "seed": self.seed,
            "set": _plain(self.set),
            "vary": [d.canonical() for d in self.vary],
            "pair": _plain(self.pairs),
        }
        if self.twins is not None:
            out["twins"] = self.twins.canonical()
        return out

    def digest(self) -> str:
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(v):
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _freeze(v):
    if isinstance(v, Mapping):
        return types.MappingProxyType({k: _freeze(x) for k, x in v.items()})
    if isinstance(v, list):
        return tuple(_freeze(x) for x in v)
    return v


def _number(v) -> bool:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    return abs(v) <= sys.float_info.max if isinstance(v, int) else math.isfinite(v)  # no OverflowError


def _dotted(key, where: str) -> str:
    if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
        raise CampaignError(f"{where}: {key!r} is not a dotted scenario key")
    return key


def _pair_numbers(key: str, law: str, v) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2 and all(_number(x) for x in v)):
        raise CampaignError(f"vary.{key}: {law} needs [a, b] (two finite numbers), got {v!r}")
    return float(v[0]), float(v[1])


def parse_distribution(key: str, raw) -> Distribution:
    """One `vary` entry -> Distribution; CampaignError naming the key on anything malformed."""
    key = _dotted(key, "vary")
    if not isinstance(raw, Mapping):
        raise CampaignError(f"vary.{key}: expected a mapping such as {{uniform: [lo, hi]}}, got {raw!r}")
    if Law.ALONG_LIMIT.value in raw:
        return parse_along_limit(key, raw)
    laws = [k for k in raw if k in {law.value for law in Law}]
    unknown = [k for k in raw if k not in laws and k not in MODIFIERS]
    if unknown:
        raise CampaignError(
            f"vary.{key}: unknown field(s) {unknown}; laws: {[law.value for law in Law]}, "
            f"modifiers: {list(MODIFIERS)}"
        )
    if len(laws) != 1:
        raise CampaignError(
            f"vary.{key}: give exactly one of {[law.value for law in Law]}, got {laws or 'none'}"
        )
    law = Law(laws[0])
    v = raw[law.value]
    if law in (Law.UNIFORM, Law.LOGUNIFORM):
        lo, hi = _pair_numbers(key, law.value, v)
        if not lo <= hi or (law is Law.LOGUNIFORM and lo <= 0.0):
            need = "0 < lo <= hi" if law is Law.LOGUNIFORM else "lo <= hi"
            raise CampaignError(f"vary.{key}: {law.value} [{lo}, {hi}] needs {need}")
        args = (lo, hi)
    elif law is Law.NORMAL:
        mean, std = _pair_numbers(key, law.value, v)
        if std < 0.0:
            raise CampaignError(f"vary.{key}: normal [mean, std] needs std >= 0, got {std}")
        args = (mean, std)
    else:
        if not isinstance(v, list) or not v:
            raise CampaignError(f"vary.{key}: {law.value} needs a non-empty list of values, got {v!r}")
        args = _freeze(v)
    size = raw.get("size")
    if size is not None and (isinstance(size, bool) or not isinstance(size, int) or size < 1):
        raise CampaignError(f"vary.{key}: size must be an integer >= 1, got {size!r}")
    same = raw.get("same", False)
    if not isinstance(same, bool):
        raise CampaignError(f"vary.{key}: same must be true or false, got {same!r}")
    if same and size is None:
        raise CampaignError(f"vary.{key}: same: true needs a size")
    clip = raw.get("clip")
    if clip is not None:
        clip = _pair_numbers(key, "clip", clip)
        if law in (Law.CHOICE, Law.GRID) or not clip[0] <= clip[1]:
            raise CampaignError(
                f"vary.{key}: clip [lo <= hi] applies to uniform, loguniform and normal draws"
            )
    times = raw.get("times")
    if times is not None:
        ok = _number(times) or (isinstance(times, list) and times and all(_number(x) for x in times))
        if not ok:
            raise CampaignError(f"vary.{key}: times must be a number or a list of numbers, got {times!r}")
        if law in (Law.CHOICE, Law.GRID) and not Distribution(key, law, args).numeric_options:
            raise CampaignError(f"vary.{key}: times needs numeric {law.value} values")
        if isinstance(times, list) and size is not None:
            raise CampaignError(f"vary.{key}: give either size or a list for times, not both")
        times = float(times) if _number(times) else tuple(float(x) for x in times)
    return Distribution(key, law, args, size, same, clip, times)


def parse_along_limit(key: str, raw: Mapping) -> Distribution:
    """`current: {along_limit: {fraction: ..., omega: ..., phase: ..., direction: sphere}}` -> a
    Distribution of law ALONG_LIMIT whose args map each field to its (scalar) Distribution."""
    where = f"vary.{key}"
    if key != ALONG_LIMIT_KEY:
        raise CampaignError(f"{where}: along_limit draws the whole current; give it on the key 'current'")
    if len(raw) != 1:
        extra = [k for k in raw if k != Law.ALONG_LIMIT.value]
        raise CampaignError(f"{where}: along_limit takes no other field or modifier, got {extra}")
    body = raw[Law.ALONG_LIMIT.value]
    if not isinstance(body, Mapping):
        raise CampaignError(
            f"{where}: along_limit needs a mapping {{fraction: {{uniform: [lo, hi]}}, omega: ..., "
            f"phase: ..., direction: sphere}}, got {body!r}"
        )
    unknown = [k for k in body if k not in ALONG_LIMIT_FIELDS]
    if unknown:
        raise CampaignError(
            f"{where}: along_limit: unknown field(s) {unknown}; fields: {list(ALONG_LIMIT_FIELDS)}"
        )
    missing = [k for k in ("fraction", "omega") if k not in body]
    if missing:
        raise CampaignError(f"{where}: along_limit needs {' and '.join(missing)} (each a distribution)")
    args = {}
    for name in ("fraction", "omega", "phase"):
        sub = body.get(name, {Law.UNIFORM.value: [0.0, TWO_PI]})
        d = parse_distribution(f"{key}.along_limit.{name}", sub)
        if d.law not in ALONG_LIMIT_LAWS or d.size is not None or d.times is not None:
            raise CampaignError(
                f"{where}: along_limit.{name} must be one scalar draw (uniform, loguniform, normal or "
                f"choice, no size or times), got {_plain(sub)!r}"
            )
        if d.law is Law.CHOICE and not d.numeric_options:
            raise CampaignError(
                f"{where}: along_limit.{name}: choice needs numbers, got {list(_plain(d.args))}"
            )
        if name != "phase" and _lowest(d) < 0.0:
            raise CampaignError(
                f"{where}: along_limit.{name} must be >= 0 (clip a normal draw), got {_plain(sub)!r}"
            )
        args[name] = d
    direction = body.get("direction", DIRECTIONS[0])
    if direction not in DIRECTIONS:
        raise CampaignError(
            f"{where}: along_limit.direction must be one of {list(DIRECTIONS)}, got {direction!r}"
        )
    args["direction"] = direction
    return Distribution(key, Law.ALONG_LIMIT, types.MappingProxyType(args))


def _lowest(d: Distribution) -> float:
    """The smallest value a scalar draw can take (-inf for an unclipped normal)."""
    if d.law is Law.CHOICE:
        return min(float(v) for v in d.args)
    if d.law is Law.NORMAL:
        return d.clip[0] if d.clip is not None else (d.args[0] if d.args[1] == 0.0 else -math.inf)
    lo = d.args[0]
    return max(lo, d.clip[0]) if d.clip is not None else lo


def parse_twins(raw, labels) -> TwinSpec | None:
    """The `twins:` section -> TwinSpec (None when absent)."""
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise CampaignError(
            f"twins: expected a mapping {{every: N, labels: [...], duration: S}}, got {raw!r}"
        )
    unknown = [k for k in raw if k not in ("every", "offset", "labels", "duration")]
    if unknown:
        raise CampaignError(
            f"twins: unknown field(s) {unknown}; fields: ['every', 'offset', 'labels', 'duration']"
        )
    every = raw.get("every")
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise CampaignError(f"twins: every must be an integer >= 1, got {every!r}")
    offset = raw.get("offset", 0)
    if isinstance(offset, bool) or not isinstance(offset, int) or not 0 <= offset < every:
        raise CampaignError(f"twins: offset must be an integer in 0 .. every - 1, got {offset!r}")
    chosen = raw.get("labels", list(labels))
    if not isinstance(chosen, list) or not chosen or any(lab not in labels for lab in chosen):
        raise CampaignError(
            f"twins: labels must be a non-empty list of pair labels {list(labels)}, got {chosen!r}"
        )
    duration = raw.get("duration")
    if duration is not None and not (_number(duration) and duration > 0):
        raise CampaignError(f"twins: duration must be a number > 0 (s) or absent, got {duration!r}")
    return TwinSpec(
        every=every,
        offset=offset,
        labels=tuple(chosen),
        duration=None if duration is None else float(duration),
    )


def _key_lines(text: str) -> dict:
    """Top-level and `vary`/`pair` keys -> 1-based line numbers (for FILE:LINE: messages)."""
    lines = {}
    try:
        root = yaml.compose(text, Loader=SpecLoader)
    except yaml.YAMLError:
        return lines
    if not isinstance(root, yaml.MappingNode):
        return lines
    for k, v in root.value:
        lines[k.value] = k.start_mark.line + 1
        if isinstance(v, yaml.MappingNode):
            for kk, _ in v.value:
                lines[f"{k.value}.{kk.value}"] = kk.start_mark.line + 1
    return lines


def load_campaign_spec(path, runs: int | None = None, set_overrides: Mapping | None = None) -> CampaignSpec:
    """Parse and validate a spec file. runs / set_overrides replace `runs` and extend `set` (command line
    overrides, e.g. the CI's 6-sample version). CampaignError with 'FILE:LINE: what' on any problem."""
    path = os.path.abspath(os.fspath(path))
    text = _read_text(path)
    try:
        raw = yaml.load(text, Loader=SpecLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise CampaignError(yaml_syntax_error(path, exc)) from None
    try:
        return _spec_from_dict(raw, path, runs, set_overrides)
    except CampaignError as exc:
        raise CampaignError(located(path, str(exc), text)) from None


def _read_text(path: str) -> str:
    try:
        return read_text(path)
    except ScenarioError as exc:  # cannot read, not UTF-8: the same one line
        raise CampaignError(str(exc)) from None


def located(path: str, msg: str, text: str | None = None, key: str | None = None) -> str:
    """'FILE:LINE: msg' with the line of the spec key ``key`` (default: the key the message starts with,
    'vary.contact.k: ...'), 'FILE: msg' where the file has no such key; on one line."""
    if text is None:
        try:
            text = _read_text(path)
        except CampaignError:
            text = ""
    msg = msg.replace("\r", "\\r").replace("\n", "\\n")
    lines = _key_lines(text)
    keys = _candidates(msg) if key is None else [key, key.split(".", 1)[0]]
    where = next((lines[k] for k in keys if k in lines), None)
    return f"{path}:{where}: {msg}" if where else f"{path}: {msg}"


def _candidates(msg: str):
    """Keys a message may be about, most specific first ('vary.contact.k: ...' -> vary.contact.k,
    vary.contact, vary)."""
    parts = msg.split(":", 1)[0].strip().split(".")
    return [".".join(parts[:i]) for i in range(len(parts), 0, -1)]


def _spec_from_dict(raw, path: str, runs, set_overrides) -> CampaignSpec:
    if not isinstance(raw, Mapping):
        raise CampaignError("top level must be a mapping with base, runs, seed, set, vary, pair")
    unknown = [k for k in raw if k not in TOP_KEYS]
    if unknown:
        raise CampaignError(f"{unknown[0]}: unknown top-level key; known: {', '.join(TOP_KEYS)}")
    base = raw.get("base")
    if not isinstance(base, str) or not base:
        raise CampaignError("base: the base scenario file (relative to the spec) is required")
    base_path = base if os.path.isabs(base) else os.path.join(os.path.dirname(path), base)
    base_path = os.path.normpath(base_path)
    if "\0" in base_path or not os.path.isfile(base_path):
        raise CampaignError(f"base: scenario file {base_path} does not exist")
    n = raw.get("runs") if runs is None else runs
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise CampaignError(f"runs: must be an integer >= 1, got {n!r}")
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise CampaignError(f"seed: must be an integer >= 0, got {seed!r}")
    fixed = raw.get("set") or {}
    if not isinstance(fixed, Mapping):
        raise CampaignError(f"set: expected a mapping of dotted scenario keys, got {fixed!r}")
    fixed = {_dotted(k, "set"): v for k, v in fixed.items()}
    fixed.update({_dotted(k, "--set"): v for k, v in (set_overrides or {}).items()})
    vary_raw = raw.get("vary") or {}
    if not isinstance(vary_raw, Mapping):
        raise CampaignError("vary: expected a mapping 'dotted key: distribution'")
    vary = tuple(parse_distribution(k, v) for k, v in vary_raw.items())
    for d in vary:
        if d.key == "seed":
            raise CampaignError(
                "vary.seed: every sample draws its own scenario seed from the campaign's seed"
            )
        if d.key in fixed:
            raise CampaignError(f"vary.{d.key}: also fixed in set; give it in one place")
    pairs_raw = raw.get("pair") or {"run": {}}
    if not isinstance(pairs_raw, Mapping) or not pairs_raw:
        raise CampaignError("pair: expected a mapping 'label: {switch: bool, ...}'")
    pairs = {}
    for label, switches in pairs_raw.items():
        if not isinstance(label, str) or not label.replace("_", "").replace("-", "").isalnum():
            raise CampaignError(f"pair: label {label!r} must be a word (letters, digits, _ and -)")
        if not isinstance(switches, Mapping):
            raise CampaignError(f"pair.{label}: expected a mapping of switches, got {switches!r}")
        entry = {}
        for name, value in switches.items():
            key = SWITCH_KEYS.get(name, name)
            if name in SWITCH_KEYS and not isinstance(value, bool):
                raise CampaignError(f"pair.{label}: switch {name} must be true or false, got {value!r}")
            entry[_dotted(key, f"pair.{label}")] = value
        pairs[label] = entry
    along = [d for d in vary if d.law is Law.ALONG_LIMIT]
    if along:
        others = [(f"set.{k}", k) for k in fixed] + [(f"vary.{d.key}", d.key) for d in vary if d not in along]
        others += [(f"pair.{lab}", k) for lab, entry in pairs.items() for k in entry]
        for owner, k in others:
            if k == ALONG_LIMIT_KEY or k.startswith(ALONG_LIMIT_KEY + "."):
                raise CampaignError(
                    f"{owner}: vary.current (along_limit) sets the whole current "
                    f"({', '.join(ALONG_LIMIT_WRITES)}); drop {k}"
                )
    twins = parse_twins(raw.get("twins"), tuple(pairs))
    return CampaignSpec(
        path=path,
        base=base_path,
        runs=int(n),
        seed=int(seed),
        set=_freeze(fixed),
        vary=vary,
        pairs=_freeze(pairs),
        twins=twins,
    )
