"""`campaign report DIR`: the summary of a campaign store, its safety-envelope figures and worst-10 table.

summarize(rows, spec, varied, wall_s) is the pure core (no I/O): counts by status, per pair label the safe
rate and the violated bounds, the paired comparison against the reference label (the pair that switches
all three CBFs off), the worst runs, the rejection reasons and, per varied key, the binned envelope (safe
fraction of completed runs per bin and label) that envelope.png draws.

write_report(dir) reads DIR/campaign.sqlite and writes, each file atomically (tmp + os.replace):
    summary.json     the summary (standard JSON: NaN and infinities are null)
    envelope.png     one panel per varied key: safe fraction per bin and pair label, runs per bin (bars)
    worst_ratio.png  empirical CDF of max_error_ratio per pair label (log x, the bound at 1); with a
                     reference pair also the paired ratios of each sample (label vs reference)
    worst10.md       the 10 worst completed runs and how to reproduce one (campaign repro DIR RUN_ID)
With no completed run the figures are not written (summary['notes'] says so).

Definitions. A run is completed when it ran (status ok or diverged); rejected and error runs are counted
but not judged. A completed run's violations are its recorded Bound values; a completed run without them
(a diverged run whose report could not be computed) counts as violating every bound, as unknown values do
in campaign_task.violated_bounds. paired_worse counts the samples on which some other label's run violates
a bound that the reference label's run of the same sample keeps (both runs completed).
"""

from __future__ import annotations

import collections
import hashlib
import json
import math
import os
import sqlite3
import tempfile
from collections.abc import Mapping, Sequence

from .store import CampaignStore, StoreError
from .task import Bound, RunStatus

CBF_SWITCH_KEYS = ("kinematic.cbf_enabled", "dynamic.velocity_cbf.enabled", "dynamic.energy_cbf.enabled")
COMPLETED = (RunStatus.OK.value, RunStatus.DIVERGED.value)
MAX_BINS = 8
N_WORST = 10
N_REASONS = 5
N_EXAMPLES = 10
ALL_BOUNDS = tuple(b.value for b in Bound)
# The thrusters' limit of current rejection per {I} axis for a diagonal current, steady or sinusoidal at
# any omega in [0.1, 0.6] rad/s: 0.5195 m/s, the smallest of the directions computed (derivation note D23).
CURRENT_LIMIT_MPS = 0.5195
WITHIN_LIMIT_FRACTION = 0.8
CATEGORICAL_LAWS = ("choice", "grid")


# ---------------------------------------------------------------------------------------------- helpers
def _num(v) -> float | None:
    """A finite float, or None (None, NaN, infinities, non-numbers)."""
    if v is None or isinstance(v, bool):
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def _json(text, default):
    if text is None:
        return default
    if not isinstance(text, str):
        return text
    try:
        return json.loads(text)
    except ValueError:
        return default


def _violations(row: Mapping) -> tuple[list[str], bool]:
    """(sorted violated bound values, known); a completed run without a list violates every bound."""
    v = _json(row.get("violations"), None)
    if not isinstance(v, list):
        return list(ALL_BOUNDS), False
    return sorted({str(x) for x in v}), True


def _draws(row: Mapping, varied: Sequence[str]) -> dict:
    """key -> recorded draw of a row: from the draws JSON, else from the key's own column."""
    d = _json(row.get("draws"), {})
    d = dict(d) if isinstance(d, Mapping) else {}
    for k in varied:
        if k not in d and row.get(k) is not None:
            v = row[k]
            d[k] = _json(v, v) if isinstance(v, str) and v.lstrip().startswith("[") else v
    return d


def _x_of(draw) -> float | None:
    """The envelope's x of a draw: the number, or max |entry| of a list of independent draws."""
    if isinstance(draw, (list, tuple)):
        xs = [_num(e) for e in draw]
        xs = [abs(x) for x in xs if x is not None]
        return max(xs) if xs and len(xs) == len(draw) else None
    return _num(draw)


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


def within_limit(rows: Sequence[Mapping], limit_mps=CURRENT_LIMIT_MPS, fraction=WITHIN_LIMIT_FRACTION):
    """The issue's envelope claim, per label, over the completed runs whose current peak
    (current_peak_mps) is at most fraction x limit_mps and whose stiffness is inside the design interval
    (k_outside_range false): {limit_mps, fraction, runs_by_label {label: {runs, bounds_kept, safe}}}."""
    by_label = {}
    for r in rows:
        if not _completed(r) or r.get("k_outside_range"):
            continue
        peak = current_peak_mps(_json(r.get("overrides"), {}) or {})
        if peak is None or peak > fraction * limit_mps:
            continue
        entry = by_label.setdefault(r.get("label"), {"runs": 0, "bounds_kept": 0, "safe": 0})
        entry["runs"] += 1
        vs, known = _violations(r)
        entry["bounds_kept"] += int(known and not vs)
        entry["safe"] += int(bool(r.get("safe")))
    return {"limit_mps": limit_mps, "fraction": fraction, "runs_by_label": by_label}


def _completed(row: Mapping) -> bool:
    return row.get("status") in COMPLETED


def _is_reference(entries: Mapping) -> bool:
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
    vary = {d.get("key"): d for d in spec.get("vary") or ()}
    done = [r for r in rows if _completed(r)]
    out = {}
    for key in varied:
        d = vary.get(key, {})
        law = d.get("law")
        args = list(d.get("args") or ())
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in args)
        listed = d.get("size") is not None and not d.get("same") and law != "grid"
        pts = []  # (x, label, safe, sample_id)
        for r in done:
            x = _x_of(_draws(r, varied).get(key))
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
    ratio = _num(row.get("max_error_ratio"))
    first = row.get("status") == RunStatus.DIVERGED.value or ratio is None
    return (0 if first else 1, -(ratio if ratio is not None else math.inf), str(row.get("run_id")))


def _top(counter: collections.Counter, n: int) -> list[dict]:
    items = sorted(counter.items(), key=lambda kv: (-kv[1], str(kv[0])))
    return [{"reason": k, "count": c} for k, c in items[:n]]


def summarize(
    rows: Sequence[Mapping],
    spec: Mapping,
    varied: Sequence[str],
    wall_s: float,
    spec_digest: str | None = None,
) -> dict:
    """The campaign summary of stored rows (CampaignStore.rows()) and the canonical spec (pure).

    Keys: planned, samples_planned, runs (rows stored), missing, completed (ok or diverged), ok, rejected,
    errors, diverged, labels, varied, pairs {label: runs (completed), safe, safe_rate, violations {bound:
    runs}, stored, rejected, errors, diverged, max_error_ratio {median, p90, max}}, paired_reference,
    paired_samples, paired_worse, paired_worse_by_label, paired_better_by_label, paired_samples_by_label,
    paired_worse_bounds, paired_worse_examples, wall_s, runs_per_hour, worst (10 runs), rejected_reasons,
    error_reasons, envelope, within_limit (see within_limit()), spec_digest, notes."""
    if hasattr(spec, "canonical"):
        spec = spec.canonical()
    varied = list(varied)
    pair_spec = dict(spec.get("pair") or {})
    labels = list(pair_spec)
    for r in rows:
        if r.get("label") not in labels:
            labels.append(r.get("label"))
    samples_planned, planned = planned_runs(spec)
    status = collections.Counter(r.get("status") for r in rows)
    done = [r for r in rows if _completed(r)]
    notes = []

    pairs = {}
    unknown = 0
    for lab in labels:
        mine = [r for r in rows if r.get("label") == lab]
        ran = [r for r in mine if _completed(r)]
        viol = dict.fromkeys(ALL_BOUNDS, 0)
        for r in ran:
            vs, known = _violations(r)
            unknown += not known
            for b in vs:
                viol[b] = viol.get(b, 0) + 1
        safe = sum(1 for r in ran if r.get("safe"))
        ratios = sorted(x for x in (_num(r.get("max_error_ratio")) for r in ran) if x is not None)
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
    if unknown:
        notes.append(f"{unknown} completed run(s) without recorded violations count as violating every bound")

    reference = next((lab for lab, entries in pair_spec.items() if _is_reference(entries or {})), None)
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
        notes.append(
            "no pair sets " + ", ".join(CBF_SWITCH_KEYS) + " all to false: no reference, no paired comparison"
        )
    else:
        others = [lab for lab in labels if lab != reference]
        by_sample = collections.defaultdict(dict)
        for r in done:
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
            ref_v = set(_violations(runs[reference])[0])
            for lab in others:
                if lab not in runs:
                    continue
                paired_samples.add(sid)
                compared[lab] += 1
                v = set(_violations(runs[lab])[0])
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
        if not others:
            notes.append(f"only the reference pair {reference!r}: nothing to compare it with")

    worst = []
    for r in sorted(done, key=_worst_key)[:N_WORST]:
        worst.append(
            {
                "run_id": r.get("run_id"),
                "label": r.get("label"),
                "sample_id": r.get("sample_id"),
                "status": r.get("status"),
                "max_error_ratio": _num(r.get("max_error_ratio")),
                "force_min_N": _num(r.get("force_min_N")),
                "force_max_N": _num(r.get("force_max_N")),
                "slack_max": _num(r.get("slack_max")),
                "safe": bool(r.get("safe")),
                "violations": _violations(r)[0],
                "draws": _draws(r, varied),
            }
        )

    wall = _num(wall_s) or 0.0
    if len(rows) < planned:
        notes.append(f"{planned - len(rows)} of {planned} planned runs not stored (campaign incomplete)")
    if not done:
        notes.append("no completed runs: envelope.png and worst_ratio.png not written")
    elif not varied:
        notes.append("no varied keys: envelope.png not written")
    return {
        "spec_digest": spec_digest if spec_digest is not None else spec_digest_of(spec),
        "planned": planned,
        "samples_planned": samples_planned,
        "runs": len(rows),
        "missing": max(0, planned - len(rows)),
        "completed": len(done),
        "ok": status[RunStatus.OK.value],
        "rejected": status[RunStatus.REJECTED.value],
        "errors": status[RunStatus.ERROR.value],
        "diverged": status[RunStatus.DIVERGED.value],
        "labels": labels,
        "varied": varied,
        "pairs": pairs,
        **paired,
        "within_limit": within_limit(rows),
        "wall_s": wall,
        "runs_per_hour": len(done) / wall * 3600.0 if wall > 0.0 else None,
        "worst": worst,
        "rejected_reasons": _top(
            collections.Counter(r.get("reason") for r in rows if r.get("status") == RunStatus.REJECTED.value),
            N_REASONS,
        ),
        "error_reasons": _top(
            collections.Counter(r.get("reason") for r in rows if r.get("status") == RunStatus.ERROR.value),
            N_REASONS,
        ),
        "envelope": envelope_bins(rows, spec, varied, labels),
        "notes": notes,
    }


def _quantile(xs: Sequence[float], q: float) -> float:
    p = (len(xs) - 1) * q
    i = int(math.floor(p))
    return xs[i] if i + 1 >= len(xs) else xs[i] + (xs[i + 1] - xs[i]) * (p - i)


def json_safe(v):
    """Plain JSON values: NaN and infinities -> None, tuples -> lists, numpy scalars -> Python numbers."""
    if isinstance(v, Mapping):
        return {str(k): json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return v
    if isinstance(v, int):
        return int(v)
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if hasattr(v, "item"):  # numpy scalar
        return json_safe(v.item())
    return str(v)


# ---------------------------------------------------------------------------------------------- worst10.md
def _cell(v, fmt: str = "{:.4g}") -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return fmt.format(v)
    return str(v).replace("|", "\\|")


def _draw_text(draw, choice: bool = False) -> str:
    """A recorded draw as text; choice: the draw is the index of a non-numeric choice ('choice i')."""
    if isinstance(draw, (list, tuple)):
        return "[" + ", ".join(_draw_text(x, choice) for x in draw) + "]"
    if choice and isinstance(draw, (int, float)) and not isinstance(draw, bool):
        return f"choice {int(draw)}"
    if isinstance(draw, float):
        return f"{draw:.4g}"
    return str(draw)


def worst_markdown(summary: Mapping, out_dir: str) -> str:
    worst = summary.get("worst") or []
    env = summary.get("envelope") or {}
    choices = {k for k, e in env.items() if e.get("x_label") in ("choice", "max choice index")}
    lines = [
        f"# Worst runs of campaign {summary.get('spec_digest')}",
        "",
        f"{summary.get('completed')} completed of {summary.get('runs')} stored runs "
        f"({summary.get('planned')} planned), ranked by max_error_ratio (diverged runs and runs without a "
        "ratio first); ratio >= 1 leaves an error bound.",
        "",
    ]
    if not worst:
        lines.append("No completed runs.")
    else:
        lines += [
            "| # | run_id | label | status | max ratio | f min [N] | f max [N] | slack max | violations "
            "| draws |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for i, w in enumerate(worst, 1):
            draws = "; ".join(f"{k}={_draw_text(v, k in choices)}" for k, v in (w.get("draws") or {}).items())
            lines.append(
                "| "
                + " | ".join(
                    [
                        str(i),
                        _cell(w["run_id"]),
                        _cell(w["label"]),
                        _cell(w["status"]),
                        _cell(w["max_error_ratio"]),
                        _cell(w["force_min_N"]),
                        _cell(w["force_max_N"]),
                        _cell(w["slack_max"]),
                        _cell(", ".join(w["violations"]) or "none"),
                        _cell(draws or "-"),
                    ]
                )
                + " |"
            )
    lines += [
        "",
        f"Reproduce one run: `campaign repro {out_dir} RUN_ID` writes {out_dir}/repro/RUN_ID.yaml, the exact "
        "scenario of the run; replay it with `headless FILE` or "
        "`run_graph --scenario FILE --analyze`.",
    ]
    if worst:
        lines.append(f"Example: `campaign repro {out_dir} {worst[0]['run_id']}`.")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------- figures
def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415 - Agg, no display
    from matplotlib.figure import Figure  # noqa: PLC0415

    fig = Figure(figsize=(w, h))
    FigureCanvasAgg(fig)
    return fig


def _log_ticks(axis, lo: float, hi: float) -> None:
    """Plain numbers on a log axis over [lo, hi]: each decade with 2 and 5, or 1..9 within a decade
    (matplotlib's default labels overlap on short ranges)."""
    from matplotlib.ticker import FuncFormatter, LogLocator  # noqa: PLC0415

    subs = tuple(float(i) for i in range(1, 10)) if 0.0 < lo and hi < 10.0 * lo else (1.0, 2.0, 5.0)

    def text(v, _pos):
        if v <= 0.0:
            return ""
        lead = round(v / 10.0 ** math.floor(math.log10(v)), 6)
        return f"{v:g}" if lead in subs else ""

    axis.set_major_locator(LogLocator(base=10.0, subs=subs))
    axis.set_major_formatter(FuncFormatter(text))
    axis.set_minor_formatter(FuncFormatter(lambda v, pos: ""))


def envelope_figure(summary: Mapping):
    env = summary["envelope"]
    keys = list(env)
    ncols = min(3, len(keys))
    nrows = math.ceil(len(keys) / ncols)
    fig = _figure(5.0 * ncols, 3.8 * nrows)
    labels = summary["labels"]
    for n, key in enumerate(keys):
        e = env[key]
        ax = fig.add_subplot(nrows, ncols, n + 1)
        bars = ax.twinx()
        bins = e["bins"]
        if e["kind"] == "categorical":
            xs = list(range(len(bins)))
            bars.bar(xs, [b["runs"] for b in bins], width=0.8, color="0.85", zorder=0)
            ax.set_xticks(xs)
            ax.set_xticklabels([b["label"] for b in bins], rotation=30 if len(bins) > 4 else 0, fontsize=8)
            ax.set_xlim(-0.6, len(bins) - 0.4)
        else:
            xs = [b["x"] for b in bins]
            lo = [b["lo"] for b in bins]
            widths = [b["hi"] - b["lo"] for b in bins]
            counts = [b["runs"] for b in bins]
            bars.bar(lo, counts, width=widths, align="edge", color="0.85", edgecolor="0.7", zorder=0)
            if e["log_x"]:
                ax.set_xscale("log")
                _log_ticks(ax.xaxis, e["edges"][0], e["edges"][-1])
        for b, x in zip(bins, xs, strict=True):
            bars.annotate(str(b["runs"]), (x, b["runs"]), ha="center", va="bottom", fontsize=7, color="0.45")
        bars.set_ylabel("completed runs per bin", color="0.45", fontsize=8)
        bars.tick_params(axis="y", colors="0.45", labelsize=7)
        bars.set_ylim(0, max([b["runs"] for b in bins] + [1]) * 1.25)
        for lab in labels:
            ys = [b["labels"].get(lab, {}).get("safe_rate") for b in bins]
            ys = [math.nan if y is None else y for y in ys]
            ax.plot(xs, ys, marker="o", label=str(lab))
        ax.set_zorder(bars.get_zorder() + 1)
        ax.patch.set_visible(False)
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel("safe fraction")
        ax.set_xlabel(e["x_label"], fontsize=8)
        ax.set_title(key, fontsize=10)
        ax.grid(True, alpha=0.3)
        if n == 0:
            ax.legend(fontsize=8, loc="lower left")
    fig.suptitle(
        f"safety envelope, campaign {summary.get('spec_digest')} ({summary['completed']} completed runs)"
    )
    fig.tight_layout()
    return fig


def ratio_figure(summary: Mapping, rows: Sequence[Mapping]):
    done = [r for r in rows if _completed(r)]
    ref = summary.get("paired_reference")
    others = [lab for lab in summary["labels"] if lab != ref]
    scatter = ref is not None and bool(others)
    fig = _figure(11.0 if scatter else 6.0, 4.5)
    ax = fig.add_subplot(1, 2 if scatter else 1, 1)
    finite = [x for x in (_num(r.get("max_error_ratio")) for r in done) if x is not None and x > 0.0]
    floor = min(finite) if finite else 1e-3
    for lab in summary["labels"]:
        mine = [r for r in done if r.get("label") == lab]
        if not mine:
            continue
        vals = sorted(max(floor, x) for x in (_num(r.get("max_error_ratio")) for r in mine) if x is not None)
        missing = len(mine) - len(vals)
        text = f"{lab} (n={len(mine)}" + (f", {missing} without a ratio)" if missing else ")")
        if vals:
            ys = [(i + 1) / len(mine) for i in range(len(vals))]
            ax.step([vals[0], *vals], [0.0, *ys], where="post", label=text)
        else:
            ax.plot([], [], label=text)
    ax.axvline(1.0, color="k", linestyle="--", linewidth=1.0, label="bound (ratio 1)")
    ax.set_xscale("log")
    if finite:
        _log_ticks(ax.xaxis, min(finite), max(finite + [1.0]))
    ax.set_xlabel("max_error_ratio (max over coordinates of |e_i| / bound)")
    ax.set_ylabel("fraction of completed runs <= x")
    ax.set_ylim(0.0, 1.02)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("worst error ratio per run")
    if scatter:
        ax2 = fig.add_subplot(1, 2, 2)
        by_sample = collections.defaultdict(dict)
        for r in done:
            by_sample[r.get("sample_id")][r.get("label")] = _num(r.get("max_error_ratio"))
        span = []
        for lab in others:
            pts = [
                (max(floor, v[ref]), max(floor, v[lab]))
                for v in by_sample.values()
                if v.get(ref) is not None and v.get(lab) is not None
            ]
            if pts:
                ax2.scatter([p[0] for p in pts], [p[1] for p in pts], s=12, alpha=0.7, label=str(lab))
                span += [p[0] for p in pts] + [p[1] for p in pts]
        lo, hi = (min(span + [1.0]) / 1.5, max(span + [1.0]) * 1.5)
        ax2.plot([lo, hi], [lo, hi], color="0.5", linewidth=1.0)
        ax2.axvline(1.0, color="k", linestyle="--", linewidth=0.8)
        ax2.axhline(1.0, color="k", linestyle="--", linewidth=0.8)
        ax2.set_xscale("log")
        ax2.set_yscale("log")
        _log_ticks(ax2.xaxis, lo, hi)
        _log_ticks(ax2.yaxis, lo, hi)
        ax2.set_xlim(lo, hi)
        ax2.set_ylim(lo, hi)
        ax2.set_xlabel(f"max_error_ratio of {ref} (reference)")
        ax2.set_ylabel("max_error_ratio of the label, same sample")
        ax2.set_title("paired samples (above the diagonal: worse than the reference)", fontsize=9)
        ax2.grid(True, which="both", alpha=0.3)
        if span:
            ax2.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


# ---------------------------------------------------------------------------------------------- I/O
def _atomic(path: str, write) -> None:
    """write(tmp_path) then os.replace(tmp_path, path); the temp file is removed on any error."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", suffix=".tmp", dir=d)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _write_text(path: str, text: str) -> None:
    def w(tmp):
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    _atomic(path, w)


def _write_png(path: str, fig) -> None:
    _atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))


def load(out_dir) -> tuple[list[dict], dict, list[str], float, str | None, list[dict]]:
    """(rows, canonical spec, varied keys, wall_s, spec_digest, sessions) of a campaign directory;
    StoreError if it holds no campaign store."""
    try:
        with CampaignStore(out_dir, create=False) as store:
            spec = store.meta("spec")
            if spec is None:
                raise StoreError(f"{out_dir}: {store.path} holds no campaign (no spec recorded)")
            return (
                store.rows(),
                spec,
                list(store.meta("varied") or []),
                store.wall_s(),
                store.meta("spec_digest"),
                store.sessions(),
            )
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{out_dir}: not a readable campaign store ({exc})") from None


def write_report(out_dir) -> tuple[dict, list[str]]:
    """Summarise DIR/campaign.sqlite into DIR/summary.json, envelope.png, worst_ratio.png, worst10.md.
    Returns (summary, written paths). StoreError if DIR holds no campaign."""
    out_dir = os.fspath(out_dir)
    rows, spec, varied, wall_s, digest, sessions = load(out_dir)
    summary = summarize(rows, spec, varied, wall_s, spec_digest=digest)
    summary["sessions"] = len(sessions)
    summary = json_safe(summary)
    files = []
    if summary["completed"]:
        if varied:
            path = os.path.join(out_dir, "envelope.png")
            _write_png(path, envelope_figure(summary))
            files.append(path)
        path = os.path.join(out_dir, "worst_ratio.png")
        _write_png(path, ratio_figure(summary, rows))
        files.append(path)
    path = os.path.join(out_dir, "worst10.md")
    _write_text(path, worst_markdown(summary, out_dir))
    files.append(path)
    path = os.path.join(out_dir, "summary.json")
    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    _write_text(path, text)
    files.insert(0, path)
    return summary, files
