"""`campaign report DIR`: the summary of a campaign store, its safety-envelope figures and worst-10 table.

write_report(dir) reads DIR/campaign.sqlite (the rows, the spec, the physical current limit recorded with
the campaign) and writes, each file atomically (tmp + os.replace):
    summary.json     the summary (uvms_campaign.summary; standard JSON: NaN and infinities are null)
    envelope.png     one panel per varied key: safe fraction per bin and pair label, runs per bin (bars)
    worst_ratio.png  empirical CDF of max_error_ratio per pair label (log x, the bound at 1); with a
                     reference pair also the paired ratios of each sample (label vs reference)
    certificate.png  (currents along the limit) each run's certified fraction of cycles against its
                     limit_fraction, and the SAFE rate per limit_fraction bin with its 95 % interval
    worst10.md       the 10 worst completed runs and how to reproduce one (campaign repro DIR RUN_ID)
    evidence.md      per label, inside / outside the design envelope: runs, certified fraction of cycles,
                     SAFE, bounds kept, certified throughout, paired-worse with their 95 % intervals; the
                     uncertified time by reason; the graph twins
With no completed run the figures are not written (summary['notes'] says so).
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import tempfile
from collections.abc import Mapping

from .figures import certificate_figure, envelope_figure, ratio_figure
from .store import CampaignStore, StoreError
from .summary import N_EXAMPLES as N_LISTED
from .summary import is_completed, paired_against, summarize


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


# ---------------------------------------------------------------------------------------------- evidence.md
def _pct(p: Mapping | None) -> str:
    """'k/n (rate %, CI lo-hi %)' of a proportion (summary.proportion)."""
    if not p or not p.get("of"):
        return "-"
    lo, hi = p["ci95"]
    return f"{p['count']}/{p['of']} ({100.0 * p['rate']:.1f} %, {100.0 * lo:.1f}-{100.0 * hi:.1f} %)"


def evidence_table(summary: Mapping) -> list[str]:
    """The markdown table of summary['evidence']: one row per label and group."""
    ev = summary.get("evidence") or {}
    lines = [
        "| label | envelope | runs | certified cycles | SAFE | bounds kept | certified throughout | "
        "paired-worse |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for lab, entry in (ev.get("labels") or {}).items():
        for g in ("inside", "outside", "all"):
            st = entry.get(g) or {}
            if not st.get("runs"):
                continue
            frac = st.get("certified_fraction_cycles")
            cyc = "-" if frac is None else f"{100.0 * frac:.3f} % of {st['cycles']}"
            worse = (ev.get("paired_worse") or {}).get(lab, {}).get(g)
            cells = [lab, g, str(st["runs"]), cyc, _pct(st["safe"]), _pct(st["bounds_kept"])]
            cells += [_pct(st["certified"]), _pct(worse) if worse else "(reference)"]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def evidence_markdown(summary: Mapping, out_dir: str) -> str:
    ev = summary.get("evidence") or {}
    lines = [
        f"# Evidence of campaign {summary.get('spec_digest')}",
        "",
        f"{summary.get('completed')} completed of {summary.get('runs')} stored runs "
        f"({summary.get('planned')} planned). Each count k/n with its rate and exact (Clopper-Pearson) "
        f"two-sided {100.0 * (ev.get('confidence') or 0.95):g} % interval. Inside the design envelope: "
        f"{ev.get('inside_definition')}. Certified cycles: pooled over the runs (no interval: the cycles of "
        "a run are not independent). Paired-worse: samples whose run leaves a bound that the reference "
        f"label's ({ev.get('reference')}) run of the same sample keeps.",
        "",
        *evidence_table(summary),
        "",
        "## Uncertified time by reason (sim s; runs with some)",
        "",
        "| label | envelope | " + " | ".join(["reason", "s", "runs"]) + " |",
        "|---|---|---|---|---|",
    ]
    for lab, entry in (ev.get("labels") or {}).items():
        for g in ("inside", "outside"):
            st = entry.get(g) or {}
            for reason, sec in (st.get("uncertified_s_by_reason") or {}).items():
                runs = (st.get("runs_uncertified_by_reason") or {}).get(reason, 0)
                lines.append(f"| {lab} | {g} | {reason} | {sec:.2f} | {runs} |")
    for lab, entry in (ev.get("labels") or {}).items():
        st = entry.get("inside") or {}
        bad = sorted(set(st.get("not_safe_runs") or []) | set(st.get("not_certified_runs") or []))
        if bad:
            lines += [
                "",
                f"Inside the envelope, {lab}: not SAFE {st.get('not_safe_runs')}, not certified "
                f"throughout {st.get('not_certified_runs')} (first {N_LISTED} each); reproduce one with "
                f"`campaign repro {out_dir} RUN_ID`.",
            ]
    pa = summary.get("paired_against")
    if pa:
        lines += [
            "",
            f"## Paired against {pa['label']}",
            "",
            f"Worse: samples whose run leaves a bound that {pa['label']}'s run of the same sample keeps; "
            "better: the other way round (samples both completed).",
            "",
            "| label | envelope | worse | better |",
            "|---|---|---|---|",
        ]
        for g, by_label in pa["groups"].items():
            for lab, p in by_label.items():
                lines.append(f"| {lab} | {g} | {_pct(p['worse'])} | {_pct(p['better'])} |")
    tw = summary.get("twins")
    lines += ["", "## Graph twins", ""]
    if not tw:
        lines.append("No twins (the spec has no twins section).")
    else:
        diff = tw.get("max_abs_diff")
        lines += [
            f"{tw['run']} of {tw['chosen']} chosen runs ran through the node graph in lockstep "
            f"({tw['samples_with_twin']} of {tw['samples_completed']} completed samples); "
            f"agree to {tw['tolerance']:g}: {_pct(tw['agree'])}; "
            f"verdicts equal: {_pct(tw['verdicts_equal'])}; "
            f"headless rerun's verdict equal to the stored row's: {_pct(tw['row_verdict_equal'])}; largest "
            f"max |dtau| {'-' if diff is None else f'{diff:.3g}'}; {tw['periods_compared']} periods "
            f"compared; lockstep timeouts {tw['lockstep_timeouts']}.",
        ]
        if tw.get("disagreeing") or tw.get("verdicts_differ"):
            lines.append(
                f"Disagreeing: {tw.get('disagreeing')}; verdicts differ: {tw.get('verdicts_differ')}."
            )
    return "\n".join(lines) + "\n"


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


def load(out_dir) -> tuple:
    """(rows, canonical spec, varied keys, wall_s, spec_digest, sessions, current limit in m/s or None,
    twin rows) of a campaign directory; StoreError if it holds no campaign store."""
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
                store.meta("current_limit_mps"),
                store.twins(),
            )
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{out_dir}: not a readable campaign store ({exc})") from None


def write_report(out_dir, against=None) -> tuple[dict, list[str]]:
    """Summarise DIR/campaign.sqlite into DIR/summary.json, envelope.png, worst_ratio.png, worst10.md.
    against: a pair label every other label is also compared with, sample by sample (summary
    paired_against). Returns (summary, written paths). StoreError if DIR holds no campaign or no such
    label."""
    out_dir = os.fspath(out_dir)
    rows, spec, varied, wall_s, digest, sessions, limit, twins = load(out_dir)
    summary = summarize(rows, spec, varied, wall_s, limit, spec_digest=digest, twins=twins)
    summary["sessions"] = len(sessions)
    if against is not None:
        labels = list(summary["labels"])
        if against not in labels:
            raise StoreError(f"{out_dir}: no pair label {against!r} (labels: {', '.join(labels)})")
        summary["paired_against"] = paired_against(rows, labels, against)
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
        if any(r.get("limit_fraction") is not None and is_completed(r) for r in rows):
            path = os.path.join(out_dir, "certificate.png")
            _write_png(path, certificate_figure(summary, rows))
            files.append(path)
    path = os.path.join(out_dir, "worst10.md")
    _write_text(path, worst_markdown(summary, out_dir))
    files.append(path)
    path = os.path.join(out_dir, "evidence.md")
    _write_text(path, evidence_markdown(summary, out_dir))
    files.append(path)
    path = os.path.join(out_dir, "summary.json")
    text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    _write_text(path, text)
    files.insert(0, path)
    return summary, files
