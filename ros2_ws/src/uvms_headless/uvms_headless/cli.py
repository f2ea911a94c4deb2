"""headless SCENARIO: one closed-loop run without DDS, judged exactly as `analyze` judges a bag.

The run is uvms_bringup.headless.run_headless (the same ControllerCore, Plant and F/T sensor the nodes
call; no ROS graph, no pacing). Its TimeSeries is turned into the arrays analyze.extract() reads from a
bag, and analyze.compute_report / plots.write_run_figures / write_report_json produce the same
report.json keys, the same SAFE verdict (analyze.safety_verdict) and the same six figures.

What the arrays hold (graph topic -> headless samples; stamps are sim time in integer ns from t = 0,
the scenario's time origin, as in the graph):
  /uvms/contact_true      every plant step (1 / physics_dt, 1 kHz): the true normal force f;
                          in_contact = f > 0 (the contact laws give f > 0 exactly when chi > 0)
  /uvms/controller_status every torque-layer cycle (controller_hz): e (the torque layer's errors),
                          e_lower / e_upper = bounds.M_lo / M_hi, b = barriers(e) (as dynamic_cbf_node),
                          b_k, b_d, b_v, xi, qp_ok, slack, residual, solve_time, inputs_ok
  /uvms/kinematic_status  every kinematic tick (kinematic_hz): e, bounds, b, b_scaled, b_k,
                          f_measured, f_desired
  /uvms/tau               every torque cycle: header stamp = the cycle time; source_stamp = the same
                          time (the F/T sensor is sampled at that tick)
Graph-only quantities a headless run does not have are null in report.json: duration_wall_s (bag log
time span), tau_rate_hz_wall / tau_period_ms_*_wall / tau_max_gap_ms_wall (bag log times),
e2e_latency_* (wrench -> tau over DDS), torque_compute_ms_* (the graph's torque cycle), message_counts
(no messages), bag (no bag), namespace (no graph).
"""

from __future__ import annotations

import argparse
import datetime
import os
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from uvms_cbf_control.status import ControlStatus

EXIT_SAFE = 0
EXIT_RUNTIME = 1
EXIT_USAGE = 2
EXIT_UNSAFE = 3  # the code `analyze --fail-unsafe` uses for UNSAFE
EXIT_INTERRUPTED = 130

# = uvms_cbf_control.dynamic_cbf_node.INPUT_PROBLEMS (tested): the statuses that make the node publish
# ControllerStatus.inputs_ok = false
INPUT_PROBLEMS = (ControlStatus.STALE_STATE, ControlStatus.STALE_REFERENCE, ControlStatus.NONFINITE_INPUT)

PROGRESS_WALL_S = 5.0  # a progress line at most this often (wall seconds)

GRAPH_ONLY_NOTE = (
    "headless run (no DDS, no bag): graph-only values are null: duration_wall_s, tau_*_wall, "
    "e2e_latency_*, torque_compute_ms_*, message_counts, bag, namespace"
)

EPILOG = """\
examples:
  headless paper                                    # 60 s, report + figures in bags/headless_<time>_paper/
  headless paper --duration 10 --out /tmp/h10 --quiet && echo SAFE
  headless paper --set contact.k=330 --set trajectory.amplitude=[0.05,0.02]
  headless paper_hard --duration 20 --switch kinematic_cbf=false --switch velocity_cbf=false \\
      --switch energy_cbf=false                      # the ablation: UNSAFE, exit code 3
  headless path/to/my_scenario.yaml
  headless bags/headless_20250101-120000_paper/scenario.yaml   # repeat a run exactly

output (into --out): report.json (the keys analyze writes; graph-only ones null), fig2_force.png,
fig3_errors.png, fig4_velocity_errors.png, barriers.png, qp_solve_time_hist.png, tau_period_hist.png,
scenario.yaml (the scenario as run: --set and --duration applied; `headless DIR/scenario.yaml` repeats
it). An existing --out directory is written into (files of the same name are replaced).

exit codes:
  0    the run is SAFE
  3    the run is UNSAFE (report.json lists unsafe_reasons; same code as analyze --fail-unsafe)
  2    bad usage, unknown or invalid scenario, bad --set / --switch (one line on stderr, nothing run)
  1    runtime failure (the run or writing the output failed; one line on stderr)
  130  interrupted (Ctrl-C); nothing written
"""


class UsageError(Exception):
    """Bad command line or scenario: exit code 2, one line."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage block (the caller prints it)
        raise UsageError(f"{message} (see headless --help)")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="headless",
        description="Run one scenario as a closed loop without DDS (uvms_bringup.headless.run_headless: "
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
        help="ablation switch kinematic_cbf, velocity_cbf, energy_cbf or actuator_limits "
        "(default: the scenario's); repeatable",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        default=None,
        help="output directory (default: bags/headless_<YYYYmmdd-HHMMSS>_<scenario name>/ under "
        "$UVMS_REPO_ROOT, else the current directory)",
    )
    p.add_argument("--no-plots", action="store_true", help="write report.json and scenario.yaml only")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


# ------------------------------------------------------------------------------ arguments


def parse_overrides(items) -> dict:
    """['a.b=VALUE', ...] -> {'a.b': yaml value}; UsageError on a malformed item."""
    import yaml

    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            raise UsageError(f"--set {item!r}: expected KEY=VALUE with a dotted scenario key")
        try:
            out[key] = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise UsageError(f"--set {item!r}: VALUE is not valid YAML ({problem})") from None
    return out


def parse_switches(items) -> dict:
    """['name=true|false', ...] -> {name: bool}; UsageError on an unknown name or value."""
    from uvms_cbf_control.core import SWITCH_NAMES

    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip().lower()
        if name not in SWITCH_NAMES:
            raise UsageError(f"--switch {item!r}: unknown switch {name!r}; known: {', '.join(SWITCH_NAMES)}")
        if not sep or value not in ("true", "false"):
            raise UsageError(f"--switch {item!r}: expected {name}=true or {name}=false")
        out[name] = value == "true"
    return out


def _check_override_path(source, key) -> None:
    """A dotted key must not pass through a value that is not a mapping (set_dotted would fail)."""
    cur = source
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        if not isinstance(cur, dict) or part not in cur:
            return  # a new section: the schema validation names an unknown key
        cur = cur[part]
        if not isinstance(cur, dict):
            raise UsageError(
                f"--set {key}: {'.'.join(parts[: i + 1])!r} is a value, not a section of the scenario"
            )


def make_scenario(name_or_path, overrides: dict, duration):
    """Load, apply overrides (and --duration as the `duration` key), re-validate. UsageError if invalid."""
    from uvms_scenario.scenario import load_scenario, thaw
    from uvms_scenario.schema import ScenarioError

    try:
        scenario = load_scenario(name_or_path)
    except ScenarioError as exc:
        raise UsageError(f"scenario {name_or_path!r}: {_one_line(exc)}") from None
    overrides = dict(overrides)
    if duration is not None:
        overrides["duration"] = float(duration)
    if not overrides:
        return scenario
    source = thaw(scenario.source)
    for key in overrides:
        _check_override_path(source, key)
    try:
        return scenario.with_overrides(overrides)
    except ScenarioError as exc:
        what = ", ".join(f"{k}={v!r}" for k, v in overrides.items())
        raise UsageError(f"scenario {scenario.name!r} with {what}: {_one_line(exc)}") from None


def _one_line(exc) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def default_out_dir(scenario_name: str) -> Path:
    root = Path(os.environ.get("UVMS_REPO_ROOT") or os.getcwd())
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    return root / "bags" / f"headless_{stamp}_{scenario_name}"


# ------------------------------------------------------------------------------ arrays


def _ns(t_s) -> np.ndarray:
    """Sim seconds (k * physics_dt) -> integer ns, as the simulator stamps (step count * dt_ns)."""
    return np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)


def headless_arrays(ts, scenario) -> dict:
    """The arrays dict analyze.extract() builds from a bag, from a headless TimeSeries (module docstring).

    Log times do not exist (None): compute_report then reports the graph-only quantities as null."""
    from uvms_cbf_control.errors import barriers

    M_lo, M_hi = np.asarray(scenario.M_lo, float), np.asarray(scenario.M_hi, float)
    m, mk = len(ts.t), len(ts.kin_t)
    stamp = _ns(ts.t)
    e_cs = np.asarray(ts.e_ctrl, dtype=float).reshape(m, -1)
    return {
        "contact": {
            "stamp_ns": _ns(ts.t_phys),
            "log_ns": None,
            "f": np.asarray(ts.f_phys, dtype=float),
            "in_contact": np.asarray(ts.f_phys, dtype=float) > 0.0,
        },
        "cs": {
            "stamp_ns": stamp,
            "log_ns": None,
            "e": e_cs,
            "e_lower": np.tile(M_lo, (m, 1)),
            "e_upper": np.tile(M_hi, (m, 1)),
            "b": barriers(e_cs, M_lo, M_hi),
            "b_k": np.asarray(ts.b_k_ctrl, dtype=float),
            "b_d": np.asarray(ts.b_d, dtype=float),
            "b_v": np.asarray(ts.b_v, dtype=float),
            "xi": np.asarray(ts.xi, dtype=float).reshape(m, -1),
            "qp_ok": np.asarray(ts.qp_ok, dtype=bool),
            "slack": np.asarray(ts.slack, dtype=float).reshape(m, -1),
            "degraded_mode": np.asarray(ts.degraded, dtype=int),
            "residual": np.asarray(ts.residual, dtype=float),
            "solve_time": np.asarray(ts.solve_time_s, dtype=float),
            "inputs_ok": np.array([s not in INPUT_PROBLEMS for s in ts.status], dtype=bool),
        },
        "tau": {
            "stamp_ns": stamp,
            "log_ns": None,
            "source_ns": stamp.copy(),
            "tau": np.asarray(ts.tau, dtype=float).reshape(m, -1),
        },
        "wrench": None,
        "ks": {
            "stamp_ns": _ns(ts.kin_t),
            "log_ns": None,
            "e": np.asarray(ts.kin_e, dtype=float).reshape(mk, -1),
            "e_lower": np.tile(M_lo, (mk, 1)),
            "e_upper": np.tile(M_hi, (mk, 1)),
            "b": np.asarray(ts.kin_b, dtype=float).reshape(mk, -1),
            "b_scaled": np.asarray(ts.kin_b_scaled, dtype=float).reshape(mk, -1),
            "b_k": np.asarray(ts.kin_b_k, dtype=float),
            "f_measured": np.asarray(ts.kin_f_used, dtype=float),
            "f_desired": np.asarray(ts.kin_f_d, dtype=float),
        },
    }


def headless_report(ts, scenario, warnings=()) -> tuple[dict, dict, dict]:
    """(arrays, params, report) of a headless run: analyze.compute_report on headless_arrays()."""
    from uvms_analysis import analyze

    arrays = headless_arrays(ts, scenario)
    params = analyze.run_params({}, scenario)
    meta = {
        "bag_name": None,
        "bag_path": None,
        "duration_wall_s": None,
        "message_counts": None,
        "warnings": [GRAPH_ONLY_NOTE, *warnings],
    }
    return arrays, params, analyze.compute_report(arrays, params, meta)


# ------------------------------------------------------------------------------ main


def _scenario_yaml(scenario, argv_text: str) -> str:
    import yaml

    from uvms_scenario.scenario import thaw

    head = (
        f"# Scenario as run by: headless {argv_text}\n"
        f"# (loaded from {scenario.path or 'n/a'}; overrides applied, defaults filled, validated)\n"
    )
    return head + yaml.safe_dump(thaw(scenario.source), sort_keys=False, default_flow_style=None)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print("headless: interrupted; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # never a traceback: one line, exit code 1
        print(f"headless: error: run failed ({type(exc).__name__}: {_one_line(exc)})", file=sys.stderr)
        return EXIT_RUNTIME


def _main(argv) -> int:
    try:
        args = build_parser().parse_args(argv)
        overrides = parse_overrides(args.overrides)
        switches = parse_switches(args.switches)
        scenario = make_scenario(args.scenario, overrides, args.duration)
        out_dir = Path(args.out) if args.out else default_out_dir(scenario.name)
        if not args.out and out_dir.exists():
            raise UsageError(f"{out_dir} already exists; pass --out DIR")
        if out_dir.exists() and not out_dir.is_dir():
            raise UsageError(f"--out {out_dir}: exists and is not a directory")
        from uvms_scenario.assembly import assemble
        from uvms_scenario.schema import ScenarioError

        try:
            assembly = assemble(scenario)
        except ScenarioError as exc:
            raise UsageError(f"scenario {scenario.name!r}: {_one_line(exc)}") from None
    except UsageError as exc:
        print(f"headless: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:  # --help
        return int(exc.code or 0)

    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    return _run(args, argv, scenario, assembly, switches, out_dir, say)


def _run(args, argv, scenario, assembly, switches, out_dir, say) -> int:
    from uvms_analysis import analyze

    from .loop import run_headless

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
        scenario, duration, switches, assembly=assembly, progress=None if args.quiet else progress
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
    scenario_text = _scenario_yaml(scenario, " ".join(shlex.join(argv).split()))

    def writer(tmp: Path):
        analyze.write_report_json(tmp / "report.json", report)
        (tmp / "scenario.yaml").write_text(scenario_text)
        if not args.no_plots:
            from uvms_analysis import plots

            plots.write_run_figures(tmp, arrays, params, report)

    analyze.atomic_write(out_dir, writer)
    say(analyze.summary_text(report))
    say(
        f"[headless] {t_end:g} s sim in {wall:.1f} s wall; wrote {out_dir / 'report.json'}, scenario.yaml"
        + ("" if args.no_plots else f" and {len(analyze.FIGURES)} figures")
    )
    return EXIT_SAFE if report["safe"] else EXIT_UNSAFE


if __name__ == "__main__":
    sys.exit(main())
