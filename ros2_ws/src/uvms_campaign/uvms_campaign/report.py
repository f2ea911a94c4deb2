"""`campaign report DIR`: the summary of a campaign store, its safety-envelope figures and worst-10 table.

write_report(dir) reads DIR/campaign.sqlite (the rows, the spec, the physical current limit recorded with
the campaign) and writes, each file atomically (tmp + os.replace):
    summary.json     the summary (uvms_campaign.summary; standard JSON: NaN and infinities are null)
    envelope.png     one panel per varied key: safe fraction per bin and pair label, runs per bin (bars)
    worst_ratio.png  empirical CDF of max_error_ratio per pair label (log x, the bound at 1); with a
                     reference pair also the paired ratios of each sample (label vs reference)
    worst10.md       the 10 worst completed runs and how to reproduce one (campaign repro DIR RUN_ID)
With no completed run the figures are not written (summary['notes'] says so).
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import tempfile
from collections.abc import Mapping

from .figures import envelope_figure, ratio_figure
from .store import CampaignStore, StoreError
from .summary import summarize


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


def load(out_dir) -> tuple[list[dict], dict, list[str], float, str | None, list[dict], float | None]:
    """(rows, canonical spec, varied keys, wall_s, spec_digest, sessions, current limit in m/s or None) of a
    campaign directory; StoreError if it holds no campaign store."""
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
            )
    except sqlite3.DatabaseError as exc:
        raise StoreError(f"{out_dir}: not a readable campaign store ({exc})") from None


def write_report(out_dir) -> tuple[dict, list[str]]:
    """Summarise DIR/campaign.sqlite into DIR/summary.json, envelope.png, worst_ratio.png, worst10.md.
    Returns (summary, written paths). StoreError if DIR holds no campaign."""
    out_dir = os.fspath(out_dir)
    rows, spec, varied, wall_s, digest, sessions, limit = load(out_dir)
    summary = summarize(rows, spec, varied, wall_s, limit, spec_digest=digest)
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
