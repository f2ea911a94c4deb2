"""compare BAG_A BAG_B: side-by-side report table and overlay plots of two runs (e.g. CBF on vs off).

Both bags are analysed afresh (same code as `analyze`, nothing is written into the bag directories).
Output (atomic, into --out, default ./compare_<A>_vs_<B>): compare.json ({"a": report, "b": report,
"labels": [...]}), compare_force.png, compare_errors.png, compare_error_ratio.png.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from uvms_ros_common.cli import ArgumentParser, UsageError, usage_error

from . import plots
from .bag_run import load_run
from .bagio import BagError
from .output import atomic_write
from .report import fmt_value, verdict_text

# keys shown first (in this order); every other scalar key of the reports follows alphabetically
MAIN_KEYS = (
    "scenario",
    "safe",
    "duration_s",
    "force_min_N",
    "force_max_N",
    "contact_lost",
    "max_error_ratio",
    "max_xi",
    "min_barrier",
    "slack_max",
    "qp_solves",
    "qp_infeasible",
    "qp_solve_us_p50",
    "qp_solve_us_p99",
    "tau_rate_hz",
    "tau_period_ms_p99",
    "tau_max_gap_ms",
    "tau_max_gap_ms_wall",
    "e2e_latency_ms_p50",
    "e2e_latency_ms_p99",
)
SKIP_KEYS = ("bag", "unsafe_reasons", "warnings")


def flatten(rep: dict, prefix: str = "") -> dict:
    """Nested dicts -> dotted keys (message_counts./uvms/tau); lists and strings kept as values."""
    out = {}
    for k, v in rep.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def table_rows(rep_a: dict, rep_b: dict) -> list:
    """[(key, value_a, value_b, delta b - a or None)] in display order. Pure."""
    fa, fb = flatten(rep_a), flatten(rep_b)
    keys = [k for k in MAIN_KEYS if k in fa or k in fb]
    rest = sorted((set(fa) | set(fb)) - set(keys) - set(SKIP_KEYS))
    rows = []
    for k in keys + rest:
        a, b = fa.get(k), fb.get(k)
        delta = None
        if (
            isinstance(a, (int, float))
            and isinstance(b, (int, float))
            and not isinstance(a, bool)
            and not isinstance(b, bool)
        ):
            delta = b - a
        rows.append((k, a, b, delta))
    return rows


def table_text(rows, label_a: str, label_b: str) -> str:
    w = max([len(r[0]) for r in rows] + [3])
    cw = max(14, len(label_a), len(label_b))
    lines = [f"{'key':<{w}}  {label_a:>{cw}}  {label_b:>{cw}}  {'B - A':>12}", "-" * (w + 2 * cw + 18)]
    for k, a, b, d in rows:
        diff = fmt_value(d) if d is not None else ""
        lines.append(f"{k:<{w}}  {fmt_value(a):>{cw}}  {fmt_value(b):>{cw}}  {diff:>12}")
    return "\n".join(lines)


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog="compare",
        description="Compare two recorded UVMS runs: prints a side-by-side table of the analysis report keys "
        "(with B - A) and writes compare.json and overlay plots of force and errors.",
        epilog="examples:\n  compare bags/run_cbf_on bags/run_cbf_off\n"
        "  compare bags/a bags/b --labels 'CBF on' 'CBF off' --out /tmp/ablation\n"
        "exit codes: 0 done, 1 unreadable bag (BagError), 2 bad usage",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("bag_a", metavar="BAG_A", help="first rosbag2 directory")
    p.add_argument("bag_b", metavar="BAG_B", help="second rosbag2 directory")
    p.add_argument(
        "--out", metavar="DIR", default=None, help="output directory (default: ./compare_<A>_vs_<B>)"
    )
    p.add_argument(
        "--labels",
        nargs=2,
        metavar=("LABEL_A", "LABEL_B"),
        default=None,
        help="names of the runs in table and plots (default: the bag directory names)",
    )
    p.add_argument("--no-plots", action="store_true", help="write compare.json only")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        return usage_error("compare", exc)
    pa, pb = Path(args.bag_a), Path(args.bag_b)
    labels = args.labels or [pa.resolve().name, pb.resolve().name]
    if labels[0] == labels[1]:
        labels = [f"A:{labels[0]}", f"B:{labels[1]}"]
    try:
        runs = []
        for p in (pa, pb):
            try:
                runs.append(load_run(p))
            except BagError as exc:
                raise BagError(f"{'BAG_A' if p is pa else 'BAG_B'}: {exc}") from exc
        (arr_a, par_a, rep_a), (arr_b, par_b, rep_b) = runs
        out = (
            Path(args.out) if args.out else Path.cwd() / f"compare_{pa.resolve().name}_vs_{pb.resolve().name}"
        )
        rows = table_rows(rep_a, rep_b)

        def writer(tmp: Path):
            (tmp / "compare.json").write_text(
                json.dumps({"labels": labels, "a": rep_a, "b": rep_b}, indent=2, allow_nan=False) + "\n"
            )
            if not args.no_plots:
                plots.write_compare_figures(tmp, [(labels[0], arr_a, par_a), (labels[1], arr_b, par_b)])

        atomic_write(out, writer)
    except BagError as exc:
        print(f"compare: error: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(table_text(rows, labels[0], labels[1]))
        for lab, rep in zip(labels, (rep_a, rep_b)):
            print(f"{lab}: {verdict_text(rep)}")
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
