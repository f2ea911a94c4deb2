"""The summary of a campaign (summary.json): pure functions of the stored rows and the canonical spec, one
per concern, composed by summarize():

  counts                planned, samples_planned, runs (rows stored), missing, completed (ok or diverged),
                        ok, rejected, errors, diverged
  pair_stats            per pair label: completed runs, safe runs and rate, violated bounds, status counts,
                        max_error_ratio quantiles
  paired_comparison     against the reference label (the pair that switches every CBF layer off, the switch
                        table's cbf_layer switches): per label and sample, the bounds the label's run
                        violates that the reference's run keeps (paired_worse) and the other way round
  within_limit          the envelope claim below a fraction of the physical current limit
  evidence              per label, inside / outside the design envelope: SAFE, bounds kept, certified
                        throughout, paired-worse, each a count with its Clopper-Pearson 95 % interval;
                        the pooled cycle-level certified fraction and the uncertified time by reason
  twins                 the graph twins (uvms_campaign.twins): agreeing to TWIN_TOL, equal verdicts
  throughput            wall_s, runs_per_hour
  worst_runs            the N_WORST worst completed runs (diverged and unknown ratio first)
  reasons               the most frequent rejection and error reasons
  envelope_bins         per varied key the binned envelope (safe fraction per bin and label, envelope.png)

Definitions. A run is completed when it ran (status ok or diverged); rejected and error runs are counted
but not judged. A completed run's safe is THE verdict (uvms_analysis.verdict) the campaign task recorded;
its bound violations are the task's bounds among its recorded violated conditions (bound_violations); a
completed run without them (a diverged run whose report could not be computed) counts as violating every
bound, as unknown values do in the verdict. paired_worse counts the samples on which some other label's run
violates a bound that the reference label's run of the same sample keeps (both runs completed).

The design envelope (issue 22): a completed run is inside when its true current is within the declared
box (current_outside_design false), its current's peak is at most ENVELOPE_LIMIT_FRACTION of the physical
limit along its own direction (limit_fraction <= 0.8) and its stiffness is in k_range (k_outside_range
false); outside when any of the three fails; unclassified when a column is missing (a run whose current
was not drawn along the limit, an old store). Every count of `evidence` comes with the exact
(Clopper-Pearson) two-sided 95 % interval of its rate, from scipy.stats.beta; the pooled certified
fraction of cycles (certified cycles / cycles over the runs) has none (cycles of a run are not independent
trials). A run without a certificate (certified null) counts as not certified throughout.
"""

from __future__ import annotations

import collections
import hashlib
import json
import math
from collections.abc import Mapping, Sequence

from uvms_analysis.verdict import BOUNDS
from uvms_cbf_control.switches import SWITCH_TABLE

from .rows import RunStatus

# the scenario keys of the switches that turn a CBF layer on or off: a pair setting all of them false is
# the reference of the paired comparison
CBF_SWITCH_KEYS = tuple(s.scenario_key for s in SWITCH_TABLE if s.cbf_layer)
COMPLETED = (RunStatus.OK.value, RunStatus.DIVERGED.value)
MAX_BINS = 8
N_WORST = 10
N_REASONS = 5
N_EXAMPLES = 10
ALL_BOUNDS = tuple(c.value for c in BOUNDS)
WITHIN_LIMIT_FRACTION = 0.8
ENVELOPE_LIMIT_FRACTION = 0.8
CATEGORICAL_LAWS = ("choice", "grid")
CONFIDENCE = 0.95
TWIN_TOL = 1e-6  # max |tau_graph - tau_headless| of a graph twin that agrees with its headless run
GROUPS = ("all", "inside", "outside")


# ---------------------------------------------------------------------------------------------- intervals
def clopper_pearson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float] | None:
    """The exact two-sided interval of a binomial rate from k successes in n trials (None for n = 0):
    [B(a/2; k, n - k + 1), B(1 - a/2; k + 1, n - k)], a = 1 - confidence, B the beta quantile; 0 at
    k = 0, 1 at k = n."""
    from scipy.stats import beta  # noqa: PLC0415 - scipy only where a summary is computed

    k, n = int(k), int(n)
    if not 0 <= k <= n:
        raise ValueError(f"need 0 <= k <= n, got k={k}, n={n}")
    if n == 0:
        return None
    a = 1.0 - confidence
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2.0, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - a / 2.0, k + 1, n - k))
    return lo, hi


def proportion(k: int, n: int) -> dict:
    """{count, of, rate, ci95}: a count of n with its rate and Clopper-Pearson 95 % interval."""
    ci = clopper_pearson(k, n)
    return {"count": int(k), "of": int(n), "rate": (k / n) if n else None, "ci95": list(ci) if ci else None}


# ---------------------------------------------------------------------------------------------- helpers
def num(v) -> float | None:
    """A finite float, or None (None, NaN, infinities, non-numbers)."""
    if v is None or isinstance(v, bool):
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def parse_json(text, default):
    if text is None:
        return default
    if not isinstance(text, str):
        return text
    try:
        return json.loads(text)
    except ValueError:
        return default


def bound_violations(row: Mapping) -> tuple[list[str], bool]:
    """(sorted violated bound values, known): the task's bounds among the row's violated verdict conditions
    (uvms_analysis.verdict: the controller's barrier, slack and QP conditions are not bounds; "bounds
    kept" ignores them, the safe verdict includes them); a completed run without a list violates every
    bound."""
    v = parse_json(row.get("violations"), None)
    if not isinstance(v, list):
        return list(ALL_BOUNDS), False
    return sorted({str(x) for x in v} & set(ALL_BOUNDS)), True


def draws_of(row: Mapping, varied: Sequence[str]) -> dict:
    """key -> recorded draw of a row: from the draws JSON, else from the key's own column."""
    d = parse_json(row.get("draws"), {})
    d = dict(d) if isinstance(d, Mapping) else {}
    for k in varied:
        if k not in d and row.get(k) is not None:
            v = row[k]
            d[k] = parse_json(v, v) if isinstance(v, str) and v.lstrip().startswith("[") else v
    return d


def x_of(draw) -> float | None:
    """The envelope's x of a draw: the number, or max |entry| of a list of independent draws."""
    if isinstance(draw, (list, tuple)):
        xs = [num(e) for e in draw]
        xs = [abs(x) for x in xs if x is not None]
        return max(xs) if xs and len(xs) == len(draw) else None
    return num(draw)


def current_peak_mps(overrides: Mapping) -> float | None:
    """max over the {I} axes of |amplitude_i| + |bias_i| + 3 gust std_i of a run's current overrides
    (None if the run does not set current.amplitude)."""
    amp = overrides.get("current.amplitude")
    if amp is None:
        return None

    def axes(v):
        return [abs(float(x)) for x in v] if isinstance(v, (list, tuple)) else [abs(float(v))] * 3

    a = axes(amp)
    b = axes(overrides.get("current.bias", 0.0))
    g = axes(overrides.get("current.gusts.std", 0.0))
    return max(ai + bi + 3.0 * gi for ai, bi, gi in zip(a, b, g))


def within_limit(rows: Sequence[Mapping], limit_mps: float, fraction=WITHIN_LIMIT_FRACTION):
    """The issue's envelope claim, per label, over the completed runs whose current peak is at most
    fraction x the physical limit and whose stiffness is inside the design interval (k_outside_range
    false): {limit_mps, fraction, runs_by_label {label: {runs, bounds_kept, safe}}}. The peak over the
    limit is the row's limit_fraction where it has one (a current along the limit: the limit along its own
    direction), else current_peak_mps / limit_mps (limit_mps: the diagonal limit of the campaign's base
    scenario, uvms_campaign.current_limit)."""
    by_label = {}
    for r in rows:
        if not is_completed(r) or r.get("k_outside_range"):
            continue
        own = num(r.get("limit_fraction"))
        if own is not None:
            if own > fraction:
                continue
        else:
            peak = current_peak_mps(parse_json(r.get("overrides"), {}) or {})
            if peak is None or peak > fraction * limit_mps:
                continue
        entry = by_label.setdefault(r.get("label"), {"runs": 0, "bounds_kept": 0, "safe": 0})
        entry["runs"] += 1
        vs, known = bound_violations(r)
        entry["bounds_kept"] += int(known and not vs)
        entry["safe"] += int(bool(r.get("safe")))
    return {"limit_mps": limit_mps, "fraction": fraction, "runs_by_label": by_label}


def is_completed(row: Mapping) -> bool:
    return row.get("status") in COMPLETED


def is_reference(entries: Mapping) -> bool:
    return all(entries.get(k) is False for k in CBF_SWITCH_KEYS)


def spec_digest_of(spec: Mapping) -> str:
    """The digest CampaignSpec.digest() gives for this canonical spec (sha256 of its sorted JSON)."""
    text = json.dumps(spec, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def planned_runs(spec: Mapping) -> tuple[int, int]:
    """(samples, runs) a canonical spec plans: runs x grid cells samples, each once per pair label."""
    cells = math.prod(len(d.get("args") or ()) for d in spec.get("vary") or () if d.get("law") == "grid")
    samples = int(spec.get("runs") or 0) * cells
    return samples, samples * max(1, len(spec.get("pair") or {}))


# ---------------------------------------------------------------------------------------------- envelope
def _choice_label(i: int, value) -> str:
    text = json.dumps(value) if not isinstance(value, str) else value
    return f"choice {i}" if isinstance(value, (Mapping, list)) or len(text) > 14 else f"choice {i}: {text}"


def envelope_bins(
    rows: Sequence[Mapping], spec: Mapping, varied: Sequence[str], labels: Sequence[str]
) -> dict:
    """Per varied key the bins of its draws over the completed runs, with each label's runs, safe runs and
    safe fraction per bin. Categorical keys (choice, grid) get one bin per value (non-numeric values: their
    index, 'choice i'); numeric keys up to MAX_BINS quantile bins of the samples' x (list draws of
    independent entries: max |entry|)."""
    vary = vary_entries(spec)
    done = [r for r in rows if is_completed(r)]
    out = {}
    for key in varied:
        d = vary.get(key, {})
        if d.get("law") == "direction":
            continue  # a unit vector: no envelope axis
        law = d.get("law")
        args = list(d.get("args") or ())
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in args)
        listed = d.get("size") is not None and not d.get("same") and law != "grid"
        pts = []  # (x, label, safe, sample_id)
        for r in done:
            x = x_of(draws_of(r, varied).get(key))
            if x is not None:
                pts.append((x, r.get("label"), bool(r.get("safe")), r.get("sample_id")))
        per_sample = {}
        for x, _, _, sid in pts:
            per_sample.setdefault(sid, x)
        xs = sorted(per_sample.values())
        distinct = sorted({p[0] for p in pts})
        if law in CATEGORICAL_LAWS or len(distinct) <= 1:
            kind = "categorical"
            if law in CATEGORICAL_LAWS and not listed:
                values = sorted({float(v) for v in args}) if numeric else [float(i) for i in range(len(args))]
                values = sorted(set(values) | set(distinct))
            else:
                values = distinct
            if law in CATEGORICAL_LAWS and not numeric:
                names = [
                    (f"max choice {int(v)}" if listed else _choice_label(int(v), args[int(v)]))
                    if 0 <= int(v) < len(args)
                    else f"choice {int(v)}"
                    for v in values
                ]
            else:
                names = [f"{v:g}" for v in values]
            edges = None
            index = {v: i for i, v in enumerate(values)}

            def which(x, index=index):
                return index[x]

            bins = [{"label": n, "x": v, "lo": v, "hi": v} for n, v in zip(names, values, strict=True)]
        else:
            kind = "continuous"
            n = min(MAX_BINS, len(distinct))
            edges = _quantile_edges(xs, n)
            geometric = law == "loguniform" and edges[0] > 0.0

            def which(x, edges=edges):
                i = 0
                while i < len(edges) - 2 and x >= edges[i + 1]:
                    i += 1
                return i

            bins = []
            for lo, hi in zip(edges[:-1], edges[1:], strict=True):
                mid = math.sqrt(lo * hi) if geometric else 0.5 * (lo + hi)
                bins.append({"label": f"{lo:.3g}..{hi:.3g}", "x": mid, "lo": lo, "hi": hi})
        counts = {lab: [[0, 0] for _ in bins] for lab in labels}
        for x, lab, safe, _ in pts:
            c = counts.setdefault(lab, [[0, 0] for _ in bins])[which(x)]
            c[0] += 1
            c[1] += int(safe)
        for i, b in enumerate(bins):
            b["runs"] = sum(c[i][0] for c in counts.values())
            b["labels"] = {
                lab: {"runs": c[i][0], "safe": c[i][1], "safe_rate": (c[i][1] / c[i][0]) if c[i][0] else None}
                for lab, c in counts.items()
            }
        if law in CATEGORICAL_LAWS and not numeric:
            x_label = "max choice index" if listed else "choice"
        else:
            x_label = "max |entry| of the draws" if listed else "draw"
        if d.get("times") is not None:
            x_label += " (before times)"
        out[key] = {
            "kind": kind,
            "law": law,
            "x_label": x_label,
            "log_x": kind == "continuous" and law == "loguniform" and bool(xs) and xs[0] > 0.0,
            "edges": edges,
            "bins": bins,
        }
    return out


def vary_entries(spec: Mapping) -> dict:
    """recorded key -> its canonical distribution: the vary entries, an along_limit entry expanded into
    current.fraction, current.omega, current.phase (their distributions) and current.direction (law
    'direction')."""
    out = {}
    for d in spec.get("vary") or ():
        if d.get("law") == "along_limit":
            args = d.get("args") or {}
            for name in ("fraction", "omega", "phase"):
                out[f"{d['key']}.{name}"] = args.get(name) or {}
            out[f"{d['key']}.direction"] = {"law": "direction", "args": [args.get("direction")]}
        else:
            out[d.get("key")] = d
    return out


def _quantile_edges(xs: Sequence[float], n: int) -> list[float]:
    """n + 1 quantile edges of sorted xs (linear interpolation), duplicates removed."""
    m = len(xs)
    edges = []
    for j in range(n + 1):
        p = (m - 1) * j / n
        i = int(math.floor(p))
        f = p - i
        e = xs[i] if i + 1 >= m else xs[i] + (xs[i + 1] - xs[i]) * f
        if not edges or e > edges[-1]:
            edges.append(e)
    if len(edges) == 1:
        edges.append(edges[0])
    return edges


# ---------------------------------------------------------------------------------------------- summary
def _worst_key(row: Mapping):
    ratio = num(row.get("max_error_ratio"))
    first = row.get("status") == RunStatus.DIVERGED.value or ratio is None
    return (0 if first else 1, -(ratio if ratio is not None else math.inf), str(row.get("run_id")))


def _top(counter: collections.Counter, n: int) -> list[dict]:
    items = sorted(counter.items(), key=lambda kv: (-kv[1], str(kv[0])))
    return [{"reason": k, "count": c} for k, c in items[:n]]


def labels_of(rows: Sequence[Mapping], spec: Mapping) -> list:
    """The spec's pair labels in file order, then any other label the rows carry."""
    labels = list(dict(spec.get("pair") or {}))
    for r in rows:
        if r.get("label") not in labels:
            labels.append(r.get("label"))
    return labels


def counts(rows: Sequence[Mapping], spec: Mapping) -> dict:
    """Planned and stored runs, by status."""
    samples_planned, planned = planned_runs(spec)
    status = collections.Counter(r.get("status") for r in rows)
    return {
        "planned": planned,
        "samples_planned": samples_planned,
        "runs": len(rows),
        "missing": max(0, planned - len(rows)),
        "completed": sum(1 for r in rows if is_completed(r)),
        "ok": status[RunStatus.OK.value],
        "rejected": status[RunStatus.REJECTED.value],
        "errors": status[RunStatus.ERROR.value],
        "diverged": status[RunStatus.DIVERGED.value],
    }


def pair_stats(rows: Sequence[Mapping], labels: Sequence) -> tuple[dict, list[str]]:
    """({label: its runs, safe runs and rate, violated bounds, status counts, max_error_ratio quantiles},
    notes)."""
    pairs, unknown = {}, 0
    for lab in labels:
        mine = [r for r in rows if r.get("label") == lab]
        ran = [r for r in mine if is_completed(r)]
        viol = dict.fromkeys(ALL_BOUNDS, 0)
        for r in ran:
            vs, known = bound_violations(r)
            unknown += not known
            for b in vs:
                viol[b] = viol.get(b, 0) + 1
        safe = sum(1 for r in ran if r.get("safe"))
        ratios = sorted(x for x in (num(r.get("max_error_ratio")) for r in ran) if x is not None)
        pairs[lab] = {
            "runs": len(ran),
            "safe": safe,
            "safe_rate": safe / len(ran) if ran else None,
            "violations": viol,
            "stored": len(mine),
            "rejected": sum(1 for r in mine if r.get("status") == RunStatus.REJECTED.value),
            "errors": sum(1 for r in mine if r.get("status") == RunStatus.ERROR.value),
            "diverged": sum(1 for r in mine if r.get("status") == RunStatus.DIVERGED.value),
            "max_error_ratio": (
                {"median": _quantile(ratios, 0.5), "p90": _quantile(ratios, 0.9), "max": ratios[-1]}
                if ratios
                else None
            ),
        }
    notes = [f"{unknown} completed run(s) without recorded violations count as violating every bound"]
    return pairs, notes if unknown else []


def reference_label(spec: Mapping):
    """The first pair label that switches every CBF layer off (None without one)."""
    pair_spec = dict(spec.get("pair") or {})
    return next((lab for lab, entries in pair_spec.items() if is_reference(entries or {})), None)


def paired_comparison(rows: Sequence[Mapping], labels: Sequence, reference) -> tuple[dict, list[str]]:
    """The paired comparison of every other label against the reference, sample by sample (completed runs
    only): (paired_* keys, notes)."""
    paired = {
        "paired_reference": reference,
        "paired_samples": None,
        "paired_worse": None,
        "paired_worse_by_label": None,
        "paired_better_by_label": None,
        "paired_samples_by_label": None,
        "paired_worse_bounds": None,
        "paired_worse_examples": None,
    }
    if reference is None:
        note = (
            "no pair sets " + ", ".join(CBF_SWITCH_KEYS) + " all to false: no reference, no paired comparison"
        )
        return paired, [note]
    others = [lab for lab in labels if lab != reference]
    by_sample = collections.defaultdict(dict)
    for r in rows:
        if is_completed(r):
            by_sample[r.get("sample_id")][r.get("label")] = r
    worse = dict.fromkeys(others, 0)
    better = dict.fromkeys(others, 0)
    compared = dict.fromkeys(others, 0)
    bounds = {lab: {} for lab in others}
    worse_samples, paired_samples, examples = set(), set(), []
    for sid in sorted(by_sample, key=lambda s: (s is None, s)):
        runs = by_sample[sid]
        if reference not in runs:
            continue
        ref_v = set(bound_violations(runs[reference])[0])
        for lab in others:
            if lab not in runs:
                continue
            paired_samples.add(sid)
            compared[lab] += 1
            v = set(bound_violations(runs[lab])[0])
            extra = sorted(v - ref_v)
            if extra:
                worse[lab] += 1
                worse_samples.add(sid)
                for b in extra:
                    bounds[lab][b] = bounds[lab].get(b, 0) + 1
                if len(examples) < N_EXAMPLES:
                    examples.append(
                        {
                            "sample_id": sid,
                            "label": lab,
                            "run_id": runs[lab].get("run_id"),
                            "reference_run_id": runs[reference].get("run_id"),
                            "bounds": extra,
                        }
                    )
            if ref_v - v:
                better[lab] += 1
    paired.update(
        paired_samples=len(paired_samples),
        paired_worse=len(worse_samples),
        paired_worse_by_label=worse,
        paired_better_by_label=better,
        paired_samples_by_label=compared,
        paired_worse_bounds=bounds,
        paired_worse_examples=examples,
    )
    return paired, [] if others else [f"only the reference pair {reference!r}: nothing to compare it with"]


def paired_against(rows: Sequence[Mapping], labels: Sequence, against) -> dict:
    """Every other label against `against` (any label, e.g. the default controller of an ablation
    campaign), sample by sample as paired_comparison, for all samples and inside / outside the design
    envelope: {'label', 'groups': {group: {label: {'worse', 'better'} as proportions of the samples both
    completed}}}. worse: the label leaves a bound that against's run of the same sample keeps; better:
    the other way round."""
    groups = {}
    for g in ("all", "inside", "outside"):
        sub = [r for r in rows if g == "all" or envelope_class(r) == g]
        p, _ = paired_comparison(sub, labels, against)
        n = p["paired_samples_by_label"] or {}
        groups[g] = {
            lab: {
                "worse": proportion(p["paired_worse_by_label"][lab], n[lab]),
                "better": proportion(p["paired_better_by_label"][lab], n[lab]),
            }
            for lab in labels
            if lab != against
        }
    return {"label": against, "groups": groups}


# ---------------------------------------------------------------------------------------------- evidence
def envelope_class(row: Mapping) -> str | None:
    """'inside' the design envelope, 'outside', or None (unclassified: a column missing); see the module
    docstring."""
    outside_current, k_out = row.get("current_outside_design"), row.get("k_outside_range")
    fraction = num(row.get("limit_fraction"))
    if outside_current is None or k_out is None or fraction is None:
        return None
    inside = not outside_current and fraction <= ENVELOPE_LIMIT_FRACTION and not k_out
    return "inside" if inside else "outside"


def kept_bounds(row: Mapping) -> bool:
    """Every task bound kept: the row's bounds_kept, else from its recorded violations."""
    if row.get("bounds_kept") is not None:
        return bool(row["bounds_kept"])
    vs, known = bound_violations(row)
    return known and not vs


def group_stats(runs: Sequence[Mapping]) -> dict:
    """Counts of completed runs: SAFE, bounds kept, certified throughout (each a proportion), the pooled
    certified fraction of cycles, the uncertified time by reason (sim s, and runs with some), and the ids of
    the runs that are not SAFE or not certified (N_EXAMPLES each)."""
    n = len(runs)
    safe = [r for r in runs if r.get("safe")]
    kept = [r for r in runs if kept_bounds(r)]
    cert = [r for r in runs if r.get("certified")]
    cycles = certified_cycles = 0
    counted = 0
    by_reason, runs_by_reason = {}, {}
    for r in runs:
        c, u = r.get("cycles"), r.get("uncertified_cycles")
        if c is not None and u is not None:
            cycles += int(c)
            certified_cycles += int(c) - int(u)
            counted += 1
        for k, v in (parse_json(r.get("uncertified_s_by_reason"), {}) or {}).items():
            v = num(v) or 0.0
            by_reason[k] = by_reason.get(k, 0.0) + v
            runs_by_reason[k] = runs_by_reason.get(k, 0) + int(v > 0.0)
    return {
        "runs": n,
        "safe": proportion(len(safe), n),
        "bounds_kept": proportion(len(kept), n),
        "certified": proportion(len(cert), n),
        "certificate_unknown": sum(1 for r in runs if r.get("certified") is None),
        "cycles": cycles,
        "certified_cycles": certified_cycles,
        "certified_fraction_cycles": certified_cycles / cycles if cycles else None,
        "runs_with_cycles": counted,
        "uncertified_s_by_reason": {k: v for k, v in sorted(by_reason.items()) if v > 0.0},
        "runs_uncertified_by_reason": {k: v for k, v in sorted(runs_by_reason.items()) if v > 0},
        "uncertified_s": sum(by_reason.values()),
        "not_safe_runs": [r.get("run_id") for r in runs if not r.get("safe")][:N_EXAMPLES],
        "not_certified_runs": [r.get("run_id") for r in runs if not r.get("certified")][:N_EXAMPLES],
        "bounds_left_runs": [r.get("run_id") for r in runs if not kept_bounds(r)][:N_EXAMPLES],
    }


def evidence(rows: Sequence[Mapping], labels: Sequence, reference) -> dict:
    """Per label and group (all, inside, outside the design envelope): group_stats; per label other than
    the reference: paired_worse (samples whose label run leaves a bound the reference's run keeps) as a
    proportion of the paired samples of the group, with the samples' ids."""
    done = [r for r in rows if is_completed(r)]
    per_label = {}
    for lab in labels:
        mine = [r for r in done if r.get("label") == lab]
        entry = {"all": group_stats(mine)}
        for g in ("inside", "outside"):
            entry[g] = group_stats([r for r in mine if envelope_class(r) == g])
        entry["unclassified"] = sum(1 for r in mine if envelope_class(r) is None)
        per_label[lab] = entry
    paired = {}
    if reference is not None:
        by_sample = collections.defaultdict(dict)
        for r in done:
            by_sample[r.get("sample_id")][r.get("label")] = r
        for lab in labels:
            if lab == reference:
                continue
            counts = {g: [0, 0, []] for g in GROUPS}
            for sid in sorted(by_sample, key=lambda s: (s is None, s)):
                runs = by_sample[sid]
                if lab not in runs or reference not in runs:
                    continue
                worse = bool(set(bound_violations(runs[lab])[0]) - set(bound_violations(runs[reference])[0]))
                for g in ("all", envelope_class(runs[lab])):
                    if g is None:
                        continue
                    counts[g][1] += 1
                    if worse:
                        counts[g][0] += 1
                        counts[g][2].append(sid)
            paired[lab] = {
                g: {**proportion(k, n), "samples": ids[:N_EXAMPLES]} for g, (k, n, ids) in counts.items()
            }
    return {
        "confidence": CONFIDENCE,
        "interval": "Clopper-Pearson (exact binomial), scipy.stats.beta",
        "inside_definition": (
            "current_outside_design false (true current within design.current_max) and limit_fraction <= "
            f"{ENVELOPE_LIMIT_FRACTION:g} (peak / physical limit along the run's own direction) and "
            "k_outside_range false (k in contact.k_range)"
        ),
        "reference": reference,
        "labels": per_label,
        "paired_worse": paired,
    }


def _bool(v):
    return None if v is None else bool(v)


def verdict_of(twin: Mapping, prefix: str) -> tuple:
    """(safe, bounds_kept, certified, violated conditions) of a twin row's 'graph' or 'headless' side."""
    return (
        _bool(twin.get(f"{prefix}_safe")),
        _bool(twin.get(f"{prefix}_bounds_kept")),
        _bool(twin.get(f"{prefix}_certified")),
        tuple(parse_json(twin.get(f"{prefix}_violations"), None) or ()),
    )


def row_verdict(row: Mapping) -> tuple:
    """A stored run row's verdict in verdict_of's form."""
    return (
        _bool(row.get("safe")),
        _bool(row.get("bounds_kept")),
        _bool(row.get("certified")),
        tuple(parse_json(row.get("violations"), None) or ()),
    )


def twin_agrees(t: Mapping) -> bool:
    """The graph run finished, every period has a recorded tau, max |dtau| <= TWIN_TOL."""
    diff = num(t.get("max_abs_diff"))
    return (
        t.get("status") == "ok"
        and bool(t.get("periods"))
        and t.get("periods_compared") == t.get("periods")
        and diff is not None
        and diff <= TWIN_TOL
    )


def twins_summary(twins: Sequence[Mapping], rows: Sequence[Mapping], spec: Mapping) -> dict | None:
    """The graph twins: how many the spec chooses among the completed runs, how many ran, agree to TWIN_TOL
    and have equal verdicts (each a proportion of the twins run), the largest difference, and the share of
    the completed samples with a twin. None when the spec has no twins section and none are stored."""
    tw = spec.get("twins")
    if tw is None and not twins:
        return None
    labels = list((tw or {}).get("labels") or spec.get("pair") or [])
    every, offset = int((tw or {}).get("every") or 1), int((tw or {}).get("offset") or 0)
    chosen = [
        r
        for r in rows
        if is_completed(r) and r.get("label") in labels and int(r["sample_id"]) % every == offset
    ]
    n = len(twins)
    ok = [t for t in twins if t.get("status") == "ok"]
    agree = [t for t in twins if twin_agrees(t)]
    equal = [t for t in ok if verdict_of(t, "graph") == verdict_of(t, "headless")]
    row_eq = [t for t in twins if t.get("row_verdict_equal") is not None]
    diffs = [d for d in (num(t.get("max_abs_diff")) for t in ok) if d is not None]
    samples = {r.get("sample_id") for r in rows if is_completed(r)}
    twin_samples = {t.get("sample_id") for t in twins}
    return {
        "spec": tw,
        "tolerance": TWIN_TOL,
        "chosen": len(chosen),
        "run": n,
        "ok": len(ok),
        "agree": proportion(len(agree), n),
        "verdicts_equal": proportion(len(equal), n),
        "row_verdict_equal": proportion(sum(1 for t in row_eq if t["row_verdict_equal"]), len(row_eq)),
        "max_abs_diff": max(diffs) if diffs else None,
        "periods_compared": sum(int(t.get("periods_compared") or 0) for t in ok),
        "lockstep_timeouts": sum(int(t.get("lockstep_timeouts") or 0) for t in ok),
        "graph_safe": sum(1 for t in ok if t.get("graph_safe")),
        "samples_with_twin": len(twin_samples),
        "samples_completed": len(samples),
        "sample_share": len(twin_samples) / len(samples) if samples else None,
        "disagreeing": [t.get("run_id") for t in twins if not twin_agrees(t)][:N_EXAMPLES],
        "verdicts_differ": [t.get("run_id") for t in twins if t not in equal][:N_EXAMPLES],
        "wall_s": sum(num(t.get("wall_s")) or 0.0 for t in twins),
    }


def throughput(rows: Sequence[Mapping], wall_s: float) -> dict:
    wall = num(wall_s) or 0.0
    done = sum(1 for r in rows if is_completed(r))
    return {"wall_s": wall, "runs_per_hour": done / wall * 3600.0 if wall > 0.0 else None}


def worst_runs(rows: Sequence[Mapping], varied: Sequence[str]) -> list[dict]:
    """The N_WORST worst completed runs by max_error_ratio (diverged runs and runs without a ratio first)."""
    done = [r for r in rows if is_completed(r)]
    return [
        {
            "run_id": r.get("run_id"),
            "label": r.get("label"),
            "sample_id": r.get("sample_id"),
            "status": r.get("status"),
            "max_error_ratio": num(r.get("max_error_ratio")),
            "force_min_N": num(r.get("force_min_N")),
            "force_max_N": num(r.get("force_max_N")),
            "slack_max": num(r.get("slack_max")),
            "safe": bool(r.get("safe")),
            "violations": bound_violations(r)[0],
            "draws": draws_of(r, varied),
        }
        for r in sorted(done, key=_worst_key)[:N_WORST]
    ]


def reasons(rows: Sequence[Mapping]) -> dict:
    """The N_REASONS most frequent reasons of the rejected and of the failed runs."""

    def top(status: RunStatus) -> list[dict]:
        return _top(
            collections.Counter(r.get("reason") for r in rows if r.get("status") == status.value), N_REASONS
        )

    return {"rejected_reasons": top(RunStatus.REJECTED), "error_reasons": top(RunStatus.ERROR)}


def coverage_notes(rows: Sequence[Mapping], spec: Mapping, varied: Sequence[str]) -> list[str]:
    """What the store lacks: planned runs not stored, no completed run (no figures), no varied key."""
    planned = planned_runs(spec)[1]
    notes = []
    if len(rows) < planned:
        notes.append(f"{planned - len(rows)} of {planned} planned runs not stored (campaign incomplete)")
    if not any(is_completed(r) for r in rows):
        notes.append("no completed runs: envelope.png and worst_ratio.png not written")
    elif not varied:
        notes.append("no varied keys: envelope.png not written")
    return notes


def summarize(
    rows: Sequence[Mapping],
    spec: Mapping,
    varied: Sequence[str],
    wall_s: float,
    current_limit_mps: float | None,
    spec_digest: str | None = None,
    twins: Sequence[Mapping] = (),
) -> dict:
    """The campaign summary of stored rows (CampaignStore.rows()) and the canonical spec (pure), the
    concerns above composed. current_limit_mps: the physical current limit of the campaign's base scenario
    (stored with the campaign; None: not recorded, within_limit is then null).

    Keys: spec_digest, the counts, labels, varied, pairs, the paired_* keys, within_limit, evidence,
    twins (null without), wall_s, runs_per_hour, worst, rejected_reasons, error_reasons, envelope, notes.
    twins: the stored twin rows (CampaignStore.twins())."""
    if hasattr(spec, "canonical"):
        spec = spec.canonical()
    varied = list(varied)
    labels = labels_of(rows, spec)
    pairs, pair_notes = pair_stats(rows, labels)
    paired, paired_notes = paired_comparison(rows, labels, reference_label(spec))
    limit_notes = (
        []
        if current_limit_mps is not None
        else ["no physical current limit recorded with the campaign: within_limit not computed"]
    )
    return {
        "spec_digest": spec_digest if spec_digest is not None else spec_digest_of(spec),
        **counts(rows, spec),
        "labels": labels,
        "varied": varied,
        "pairs": pairs,
        **paired,
        "within_limit": None if current_limit_mps is None else within_limit(rows, current_limit_mps),
        "evidence": evidence(rows, labels, reference_label(spec)),
        "twins": twins_summary(list(twins), rows, spec),
        **throughput(rows, wall_s),
        "worst": worst_runs(rows, varied),
        **reasons(rows),
        "envelope": envelope_bins(rows, spec, varied, labels),
        "notes": pair_notes + paired_notes + coverage_notes(rows, spec, varied) + limit_notes,
    }


def _quantile(xs: Sequence[float], q: float) -> float:
    p = (len(xs) - 1) * q
    i = int(math.floor(p))
    return xs[i] if i + 1 >= len(xs) else xs[i] + (xs[i + 1] - xs[i]) * (p - i)
