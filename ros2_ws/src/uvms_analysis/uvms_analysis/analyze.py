"""analyze BAG: safety / timing report (report.json) and figures of one recorded run.

A thin shell: uvms_analysis.bag_run.load_run reads the bag into RunArrays and its scenario.yaml into
RunParams and computes the report (uvms_analysis.report: the metrics of uvms_analysis.metrics, whose
docstring defines every key, and THE verdict of uvms_analysis.verdict); uvms_analysis.plots draws the
figures; everything is written at once into the output directory (uvms_analysis.output).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uvms_ros_common.cli import ArgumentParser, UsageError, usage_error

from . import plots
from .bag_run import load_run
from .bagio import BagError
from .output import atomic_write, write_report_json
from .report import summary_text

EPILOG = """\
examples:
  analyze bags/20250101-120000_paper
  analyze bags/run --out /tmp/run_report --no-plots
  analyze bags/run --quiet --fail-unsafe && echo safe     # prints safe only for a SAFE run

exit codes:
  0  analysed: SAFE, or UNSAFE without --fail-unsafe (the verdict is in report.json and the summary)
  3  analysed, UNSAFE, with --fail-unsafe
  1  unreadable bag (not a bag, cut, missing topics; nothing written)
  2  bad usage
"""


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog="analyze",
        description="Analyse one recorded UVMS run (rosbag2 MCAP directory): writes report.json "
        "(force range, contact, error/bound ratios, xi, barriers, QP status and timing, tau "
        "rate and gaps, end-to-end latency, SAFE verdict) and PNG figures (paper Figs 2-4, "
        "barriers, QP solve time and tau period histograms), and prints a summary table.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("bag", metavar="BAG", help="rosbag2 directory (metadata.yaml + .mcap + scenario.yaml)")
    p.add_argument("--out", metavar="DIR", default=None, help="output directory (default: the bag directory)")
    p.add_argument("--no-plots", action="store_true", help="write report.json only")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--fail-unsafe", action="store_true", help="exit with code 3 when the verdict is UNSAFE")
    p.add_argument(
        "--namespace",
        metavar="NS",
        default=None,
        help="the graph's namespace in the bag (default: found from the bag's topics, /uvms for a default "
        "run; needed only when a bag holds several graphs)",
    )
    return p


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        return usage_error("analyze", exc)
    try:
        arrays, params, report = load_run(args.bag, args.namespace)
        out_dir = Path(args.out) if args.out else Path(args.bag)

        def writer(tmp: Path):
            write_report_json(tmp / "report.json", report)
            if not args.no_plots:
                plots.write_run_figures(tmp, arrays, params, report)

        atomic_write(out_dir, writer)
    except BagError as exc:
        print(f"analyze: error: {exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(summary_text(report))
        print(
            f"wrote {out_dir / 'report.json'}"
            + ("" if args.no_plots else f" and {len(plots.FIGURES)} figures")
        )
    return 3 if (args.fail_unsafe and not report["safe"]) else 0


if __name__ == "__main__":
    sys.exit(main())
