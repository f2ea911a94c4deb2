"""headless SCENARIO: one closed-loop run without DDS, judged exactly as `analyze` judges a bag.

A thin shell: the run is uvms_headless.loop.run_headless (the same ControllerCore, Plant and F/T sensor
the nodes call; no ROS graph, no pacing); uvms_headless.report turns its TimeSeries into the RunArrays a bag
gives and computes the same report.json keys with the same SAFE verdict (uvms_analysis.verdict);
uvms_analysis.plots draws the same six figures.
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import shlex
import sys
import time
from pathlib import Path

from uvms_analysis import plots
from uvms_analysis.output import atomic_write, write_report_json
from uvms_analysis.report import summary_text
from uvms_cbf_control.switches import SWITCH_NAMES
from uvms_ros_common.cli import (
    ArgumentParser,
    UsageError,
    one_line,
    parse_overrides,
    parse_switches,
    usage_error,
)
from uvms_ros_common.scenario_cli import make_scenario, scenario_yaml
from uvms_scenario.assembly import assemble
from uvms_scenario.schema import ScenarioError

from .loop import run_headless
from .report import headless_report

EXIT_SAFE = 0
EXIT_RUNTIME = 1
EXIT_UNSAFE = 3  # the code `analyze --fail-unsafe` uses for UNSAFE
EXIT_INTERRUPTED = 130

PROGRESS_WALL_S = 5.0  # a progress line at most this often (wall seconds)

EPILOG = """\
examples:
  headless paper                                    # 60 s, report + figures in bags/headless_<time>_paper/
  headless paper --duration 10 --out /tmp/h10 --quiet && echo SAFE
  headless paper --set contact.k=330 --set trajectory.amplitude=[0.05,0.02]
  headless paper_hard --duration 20 --switch kinematic_cbf=false --switch velocity_cbf=false \\
      --switch energy_cbf=false                      # the ablation: UNSAFE, exit code 3
  headless paper --duration 10 --actuation-delay 10 --actuation-jitter 20   # the graph's delay, compensated
  headless path/to/my_scenario.yaml
  headless bags/headless_20250101-120000_paper/scenario.yaml   # repeat a run exactly

output (into --out): report.json (the keys analyze writes; graph-only ones null), fig2_force.png,
fig3_errors.png, fig4_velocity_errors.png, barriers.png, qp_solve_time_hist.png, tau_period_hist.png,
scenario.yaml (the scenario as run: --set and --duration applied; `headless DIR/scenario.yaml` repeats
it). An existing --out directory is written into (files of the same name are replaced).

exit codes:
  0    the run is SAFE
  3    the run is not SAFE: UNSAFE or TIMING FAILURE (report.json's verdict and unsafe_reasons; same
       code as analyze --fail-unsafe)
  2    bad usage, unknown or invalid scenario, bad --set / --switch (one line on stderr, nothing run)
  1    runtime failure (the run or writing the output failed; one line on stderr)
  130  interrupted (Ctrl-C); nothing written
"""


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog="headless",
        description="Run one scenario as a closed loop without DDS (uvms_headless.loop.run_headless: "
        "the controller core the nodes call, the true plant at 1 kHz, the noisy F/T sensor) and write "
        "the same report.json and figures `analyze` writes for a recorded bag, with the same SAFE "
        "verdict, plus the scenario as run (scenario.yaml). Prints the analysis table and the verdict.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="scenario name (share/uvms_scenario/scenarios/NAME.yaml through the ament index) or YAML path",
    )
    p.add_argument(
        "--duration",
        metavar="S",
        type=float,
        default=None,
        help="sim seconds to run (default: the scenario's duration); recorded as duration in scenario.yaml",
    )
    p.add_argument(
        "--set",
        dest="overrides",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="scenario key override (dotted key, VALUE parsed as YAML), e.g. contact.k=330 or "
        "trajectory.amplitude=[0.05,0.02]; repeatable; the result is re-validated",
    )
    p.add_argument(
        "--switch",
        dest="switches",
        metavar="NAME=true|false",
        action="append",
        default=[],
        help=f"ablation switch {', '.join(SWITCH_NAMES)} (default: the scenario's); repeatable",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output directory (default: bags/headless_<YYYYmmdd-HHMMSS>_<scenario name>/ under "
        "$UVMS_REPO_ROOT, else the current directory)",
    )
    p.add_argument(
        "--actuation-delay",
        metavar="MS",
        type=float,
        default=0.0,
        help="ms from a state's time until the command computed for it acts, as in the free-running graph "
        "(whole control periods; default 0: the synchronous loop, equal to lockstep). The controller "
        "gets the plant's reports of what acts and compensates the delay (derivation note D32)",
    )
    p.add_argument(
        "--actuation-jitter",
        metavar="MS",
        type=float,
        default=0.0,
        help="plus a uniform draw in [0, MS] per command (whole control periods; seeded by the scenario)",
    )
    p.add_argument("--no-plots", action="store_true", help="write report.json and scenario.yaml only")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def default_out_dir(scenario_name: str) -> Path:
    root = Path(os.environ.get("UVMS_REPO_ROOT") or os.getcwd())
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    return root / "bags" / f"headless_{stamp}_{scenario_name}"


# ------------------------------------------------------------------------------ main


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("headless: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # never a traceback: one line, exit code 1
        print(f"headless: error: run failed ({type(exc).__name__}: {one_line(exc)})", file=sys.stderr)
        return EXIT_RUNTIME


def _main(argv) -> int:
    try:
        args = build_parser().parse_args(argv)
        overrides = parse_overrides(args.overrides)
        switches = parse_switches(args.switches, SWITCH_NAMES)
        scenario = make_scenario(args.scenario, overrides, args.duration)
        for flag, ms in (
            ("--actuation-delay", args.actuation_delay),
            ("--actuation-jitter", args.actuation_jitter),
        ):
            if not (math.isfinite(ms) and 0.0 <= ms <= 1000.0):
                raise UsageError(f"{flag} {ms:g}: must be a finite number of ms in [0, 1000]")
        out_dir = Path(args.out) if args.out else default_out_dir(scenario.name)
        if not args.out and out_dir.exists():
            raise UsageError(f"{out_dir} already exists; pass --out DIR")
        if out_dir.exists() and not out_dir.is_dir():
            raise UsageError(f"--out {out_dir}: exists and is not a directory")
        try:
            assembly = assemble(scenario)
        except ScenarioError as exc:
            raise UsageError(f"scenario {scenario.name!r}: {one_line(exc)}") from None
    except UsageError as exc:
        return usage_error("headless", exc)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)

    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    return _run(args, argv, scenario, assembly, switches, out_dir, say)


def _run(args, argv, scenario, assembly, switches, out_dir, say) -> int:
    duration = float(scenario.duration)
    sw_text = ", ".join(f"{k}={'on' if v else 'OFF'}" for k, v in switches.items()) or "scenario's"
    say(f"[headless] scenario {scenario.name!r} ({scenario.path}), {duration:g} s sim, switches {sw_text}")
    wall0 = time.monotonic()
    last = [wall0]

    def progress(t, t_end):
        now = time.monotonic()
        if now - last[0] >= PROGRESS_WALL_S:
            last[0] = now
            say(f"[headless] t = {t:6.1f} / {t_end:g} s sim, {now - wall0:6.1f} s wall")

    ts = run_headless(
        scenario,
        duration,
        switches,
        assembly=assembly,
        progress=None if args.quiet else progress,
        actuation_delay_s=1e-3 * args.actuation_delay,
        actuation_jitter_s=1e-3 * args.actuation_jitter,
    )
    wall = time.monotonic() - wall0
    warnings = []
    dt = scenario.rates.physics_dt
    t_end = (len(ts.t_phys) - 1) * dt
    if len(ts.t_phys) - 1 < int(round(duration / dt)):
        warnings.append(f"plant state not finite at t = {t_end:.3f} s: the run stopped early")
    if not len(ts.t):
        raise RuntimeError(f"no controller cycle ran (plant state not finite at t = {t_end:.3f} s)")
    arrays, params, report = headless_report(ts, scenario, warnings)
    scenario_text = scenario_yaml(scenario, "headless " + " ".join(shlex.join(argv).split()))

    def writer(tmp: Path):
        write_report_json(tmp / "report.json", report)
        (tmp / "scenario.yaml").write_text(scenario_text)
        if not args.no_plots:
            plots.write_run_figures(tmp, arrays, params, report)

    atomic_write(out_dir, writer)
    say(summary_text(report))
    say(
        f"[headless] {t_end:g} s sim in {wall:.1f} s wall; wrote {out_dir / 'report.json'}, scenario.yaml"
        + ("" if args.no_plots else f" and {len(plots.FIGURES)} figures")
    )
    return EXIT_SAFE if report["safe"] else EXIT_UNSAFE


if __name__ == "__main__":
    sys.exit(main())
