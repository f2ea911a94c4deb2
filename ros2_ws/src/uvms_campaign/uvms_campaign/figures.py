"""The figures of a campaign report (matplotlib, Agg; no display): envelope.png and worst_ratio.png, drawn
from a summary (uvms_campaign.summary) and the stored rows."""

from __future__ import annotations

import collections
import math
from collections.abc import Mapping, Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import FuncFormatter, LogLocator

from .summary import is_completed, num


def _figure(w: float, h: float):
    fig = Figure(figsize=(w, h))
    FigureCanvasAgg(fig)
    return fig


def _log_ticks(axis, lo: float, hi: float) -> None:
    """Plain numbers on a log axis over [lo, hi]: each decade with 2 and 5, or 1..9 within a decade
    (matplotlib's default labels overlap on short ranges)."""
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
    done = [r for r in rows if is_completed(r)]
    ref = summary.get("paired_reference")
    others = [lab for lab in summary["labels"] if lab != ref]
    scatter = ref is not None and bool(others)
    fig = _figure(11.0 if scatter else 6.0, 4.5)
    ax = fig.add_subplot(1, 2 if scatter else 1, 1)
    finite = [x for x in (num(r.get("max_error_ratio")) for r in done) if x is not None and x > 0.0]
    floor = min(finite) if finite else 1e-3
    for lab in summary["labels"]:
        mine = [r for r in done if r.get("label") == lab]
        if not mine:
            continue
        vals = sorted(max(floor, x) for x in (num(r.get("max_error_ratio")) for r in mine) if x is not None)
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
            by_sample[r.get("sample_id")][r.get("label")] = num(r.get("max_error_ratio"))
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


def certificate_figure(summary: Mapping, rows: Sequence[Mapping]):
    """certificate.png (runs with a current along the limit): left, each run's certified fraction of cycles
    against its current's peak over the physical limit along its own direction (the labels other than the
    paired reference; inside the design envelope filled, outside hollow, not SAFE marked x); right, per
    label and 0.1-wide bin of limit_fraction, the SAFE rate with its Clopper-Pearson 95 % interval."""
    from .summary import ENVELOPE_LIMIT_FRACTION, envelope_class, proportion  # noqa: PLC0415

    done = [r for r in rows if is_completed(r) and num(r.get("limit_fraction")) is not None]
    ref = summary.get("paired_reference")
    fig = _figure(13.0, 4.6)
    ax = fig.add_subplot(1, 2, 1)
    for lab in summary["labels"]:
        if lab == ref:
            continue
        mine = [r for r in done if r.get("label") == lab and num(r.get("certified_fraction")) is not None]
        for cls, filled in (("inside", True), ("outside", False)):
            pts = [r for r in mine if envelope_class(r) == cls]
            ok = [r for r in pts if r.get("safe")]
            bad = [r for r in pts if not r.get("safe")]
            xs, ys = [num(r["limit_fraction"]) for r in ok], [num(r["certified_fraction"]) for r in ok]
            ax.scatter(
                xs,
                ys,
                s=14,
                facecolors=None if filled else "none",
                edgecolors="C0" if filled else "C1",
                c="C0" if filled else None,
                label=f"{lab}, {cls} the envelope, SAFE (n={len(ok)})",
            )
            if bad:
                ax.scatter(
                    [num(r["limit_fraction"]) for r in bad],
                    [num(r["certified_fraction"]) for r in bad],
                    s=30,
                    marker="x",
                    c="C3",
                    label=f"{lab}, {cls}, not SAFE (n={len(bad)})",
                )
    ax.axvline(ENVELOPE_LIMIT_FRACTION, color="k", linestyle="--", linewidth=0.8)
    ax.axvline(1.0, color="0.4", linestyle=":", linewidth=0.8)
    ax.set_xlabel("current peak / physical limit along its own direction (limit_fraction)")
    ax.set_ylabel("certified fraction of the run's cycles")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("the controller's certificate per run", fontsize=10)
    ax2 = fig.add_subplot(1, 2, 2)
    width = 0.1
    top = max([num(r["limit_fraction"]) for r in done] + [1.0])
    nbins = int(math.ceil(top / width - 1e-9))
    for j, lab in enumerate(summary["labels"]):
        mine = [r for r in done if r.get("label") == lab]
        xs, ys, lo, hi = [], [], [], []
        for b in range(nbins):
            inb = [
                r
                for r in mine
                if b * width <= num(r["limit_fraction"]) < (b + 1) * width
                or (b == nbins - 1 and num(r["limit_fraction"]) == (b + 1) * width)
            ]
            if not inb:
                continue
            p = proportion(sum(1 for r in inb if r.get("safe")), len(inb))
            x = (b + 0.5) * width + (j - 0.5) * 0.015
            xs.append(x)
            ys.append(p["rate"])
            lo.append(p["rate"] - p["ci95"][0])
            hi.append(p["ci95"][1] - p["rate"])
        ax2.errorbar(xs, ys, yerr=[lo, hi], fmt="o-", capsize=3, markersize=4, label=str(lab))
    ax2.axvline(ENVELOPE_LIMIT_FRACTION, color="k", linestyle="--", linewidth=0.8)
    ax2.axvline(1.0, color="0.4", linestyle=":", linewidth=0.8)
    ax2.set_xlabel("limit_fraction (bins of 0.1)")
    ax2.set_ylabel("SAFE rate, 95 % Clopper-Pearson interval")
    ax2.set_ylim(-0.03, 1.03)
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8, loc="lower left")
    ax2.set_title("SAFE rate against the fraction of the limit (all stiffnesses and noise)", fontsize=10)
    fig.tight_layout()
    return fig
