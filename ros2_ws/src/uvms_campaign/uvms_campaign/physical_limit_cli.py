"""physical_limit: the largest sea current the true plant's actuators can reject (derivation note D23).

Station keeping at the scenario's contact posture q0, at zero velocity, pressing on the wall with f_d:
the generalized force paper eq. (7) asks for (drag, added-mass inertia of the current, Munk moment,
restoring, contact reaction; the true plant model's own terms) must be produced by the 8 thrusters
within [f_min, f_max] (an LP) and by the arm joints within dynamic.joint_effort_max. No controller is
involved: this is the physical limit any controller is bounded by. The computation is
uvms_scenario.physical_limit; this tool prints its table (markdown) and optionally writes the numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from uvms_ros_common.cli import ArgumentParser, UsageError, usage_error
from uvms_scenario.assembly import assemble
from uvms_scenario.physical_limit import (
    DOF_NAMES,
    OMEGAS,
    PHASES,
    feasible,
    limit,
    problem_of,
    standard_cases,
    station_keeping_wrench,
    surge_closed_form,
)
from uvms_scenario.scenario import load_scenario
from uvms_scenario.schema import ScenarioError

from .current_limit import TABLE_TOL

EXIT_OK = 0
EXIT_RUNTIME = 1

EPILOG = """\
rows: steady currents along +-x, +-y, +-z of {I} and +-(1,1,1) (A per axis), then the paper's shape
A sin(omega t) (1,1,1) for each --omega; A is bisected to --tol m/s; a sinusoid is checked at --phases
phases per period plus its velocity peaks, the worst one refined.

columns: A = the largest rejectable amplitude per {I} axis (m/s); peak abs(v) = its peak speed A |u|;
worst wt = the phase omega t where the limit is met first; binding load = each DOF's share of the load on
the binding face of the thrust polytope (LP duals), largest first; thrusters = those whose bound binds
(T1..T4 horizontal, T5..T8 vertical; max = f_max, min = f_min); max abs(tau_j) = the largest joint effort
there (N m) against dynamic.joint_effort_max.

examples:
  physical_limit                                   # paper scenario, default omegas
  physical_limit --scenario paper --omega 0.25 0.5 --json /tmp/limit.json
  physical_limit --scenario path/to/scenario.yaml --f-d 5

exit codes: 0 table printed; 2 bad usage or invalid scenario (one line on stderr); 1 runtime failure
"""


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog="physical_limit",
        description=__doc__,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--scenario",
        metavar="NAME_OR_PATH",
        default="paper",
        help="scenario name (share/uvms_scenario/scenarios/NAME.yaml) or YAML path (default: paper)",
    )
    p.add_argument(
        "--omega",
        metavar="W",
        nargs="+",
        type=float,
        default=None,
        help="angular frequencies of the sinusoidal rows, rad/s, > 0 (default: the scenario's own omega "
        f"if it is the same on x, y, z, then {' '.join(f'{w:g}' for w in OMEGAS)})",
    )
    p.add_argument(
        "--f-d",
        dest="f_d",
        metavar="N",
        type=float,
        default=None,
        help="normal force pressed on the wall, N >= 0 (default: the largest f_d of the scenario's profile)",
    )
    p.add_argument(
        "--phases",
        metavar="K",
        type=int,
        default=PHASES,
        help=f"phases sampled per period of a sinusoid, >= 8 (default {PHASES})",
    )
    p.add_argument(
        "--tol",
        metavar="M_S",
        type=float,
        default=TABLE_TOL,
        help=f"bisection tolerance, m/s (default {TABLE_TOL:g}, so that the 4 decimals printed are "
        "meaningful; the table shows the largest amplitude found feasible)",
    )
    p.add_argument("--json", metavar="FILE", default=None, help="also write every number to FILE (JSON)")
    return p


def _one_line(exc) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def check_args(args) -> None:
    if args.omega is not None:
        bad = [w for w in args.omega if not (math.isfinite(w) and w > 0.0)]
        if bad:
            raise UsageError(f"--omega: every value must be a finite number > 0 rad/s, got {bad[0]:g}")
    if args.f_d is not None and not (math.isfinite(args.f_d) and args.f_d >= 0.0):
        raise UsageError(f"--f-d: must be a finite number >= 0 N, got {args.f_d:g}")
    if args.phases < 8:
        raise UsageError(f"--phases: must be >= 8, got {args.phases}")
    if not (math.isfinite(args.tol) and 0.0 < args.tol <= 0.1):
        raise UsageError(f"--tol: must be in (0, 0.1] m/s, got {args.tol:g}")
    if args.json is not None:
        parent = os.path.dirname(os.path.abspath(args.json))
        if not os.path.isdir(parent):
            raise UsageError(f"--json {args.json!r}: directory {parent!r} does not exist")


def default_omegas(scenario) -> list:
    """The scenario's own omega (if one value on x, y and z, > 0) followed by OMEGAS, without repeats."""
    own = np.asarray(scenario.current.omega, dtype=float)
    out = []
    if own.size and np.all(own == own[0]) and own[0] > 0.0:
        out.append(float(own[0]))
    out += [w for w in OMEGAS if not any(abs(w - o) < 1e-12 for o in out)]
    return out


def _thrusters(feas) -> str:
    names = [f"T{i + 1} max" for i in feas.at_max] + [f"T{i + 1} min" for i in feas.at_min]
    return ", ".join(sorted(names)) or "-"


def _shares(shares, floor: float = 0.05) -> str:
    order = np.argsort(-np.abs(shares))
    parts = [f"{DOF_NAMES[i]} {100.0 * shares[i]:.0f} %" for i in order if abs(shares[i]) >= floor]
    return ", ".join(parts) or "-"


def compute(scenario_name_or_path, omegas=None, f_d=None, phases=PHASES, tol=TABLE_TOL) -> dict:
    """Everything the table and the JSON file show (UsageError for an invalid scenario)."""
    try:
        scenario = load_scenario(scenario_name_or_path)
        assembly = assemble(scenario)
    except ScenarioError as exc:
        raise UsageError(f"scenario {scenario_name_or_path!r}: {_one_line(exc)}") from None
    problem = problem_of(assembly, f_d)
    omegas = default_omegas(scenario) if omegas is None else [float(w) for w in omegas]
    tau0 = station_keeping_wrench(problem.model, problem.q0, problem.lambda_I, np.zeros(3), np.zeros(3))
    zero = feasible(tau0, problem.allocation, problem.joint_effort_max)
    rows = []
    for label, direction, omega in standard_cases(omegas):
        lim = limit(problem, direction, omega, phases=phases, tol=tol)
        u = np.asarray(direction, dtype=float)
        rows.append(
            {
                "case": label,
                "direction_I": u.tolist(),
                "omega": omega,
                "amplitude": lim.amplitude,
                "peak_speed": lim.amplitude * float(np.linalg.norm(u)),
                "bounded": lim.bounded,
                "worst_phase": lim.phase,
                "binding": lim.binding,
                "load_shares": dict(zip(DOF_NAMES[:6], lim.shares.tolist(), strict=True)),
                "thrusters_at_max": [f"T{i + 1}" for i in lim.at_limit.at_max],
                "thrusters_at_min": [f"T{i + 1}" for i in lim.at_limit.at_min],
                "thrust_margin_above_limit": lim.at_limit.thrust_margin,
                "joint_margin_above_limit": lim.at_limit.joint_margin,
                "max_joint_effort": float(np.max(np.abs(lim.tau_req[6:]))),
                "tau_req_above_limit": dict(zip(DOF_NAMES, lim.tau_req.tolist(), strict=True)),
                "parts_above_limit": {
                    k: dict(zip(DOF_NAMES, v.tolist(), strict=True)) for k, v in lim.parts.items()
                },
                "_summary": (_shares(lim.shares), _thrusters(lim.at_limit)),
            }
        )
    return {
        "scenario": scenario.name,
        "f_d": float(problem.lambda_I[:3] @ np.asarray(assembly.plane.n_s_I, float)),
        "thrust_min": float(problem.allocation.f_min.min()),
        "thrust_max": float(problem.allocation.f_max.max()),
        "joint_effort_max": problem.joint_effort_max,
        "tol": tol,
        "phases": phases,
        "q0": problem.q0.tolist(),
        "zero_current": {
            "thrust_margin": zero.thrust_margin,
            "joint_margin": zero.joint_margin,
            "tau_req": dict(zip(DOF_NAMES, tau0.tolist(), strict=True)),
        },
        "closed_form_surge": {"+x": surge_closed_form(problem, 1.0), "-x": surge_closed_form(problem, -1.0)},
        "rows": rows,
    }


def format_table(result) -> str:
    r = result
    zero = r["zero_current"]
    head = [
        f"Physical limit of current rejection, scenario {r['scenario']} (derivation note D23): station "
        f"keeping at q0, zero velocity, f_d = {r['f_d']:g} N on the wall, true plant model; thrusters in "
        f"[{r['thrust_min']:g}, {r['thrust_max']:g}] N, joints within {r['joint_effort_max']:g} N m.",
        f"No current: thrust headroom {zero['thrust_margin']:.2f} N per thruster, joint headroom "
        f"{zero['joint_margin']:.2f} N m. Closed-form surge estimate (vehicle drag only): "
        f"+x {r['closed_form_surge']['+x']:.3f} m/s, -x {r['closed_form_surge']['-x']:.3f} m/s.",
        "",
        "| current | omega (rad/s) | A (m/s per axis) | peak abs(v) (m/s) | worst wt (rad) | binding load | "
        "thrusters at a bound | max abs(tau_j) (N m) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    lines = []
    for row in r["rows"]:
        amp = f"{row['amplitude']:.4f}" if row["bounded"] else f">= {row['amplitude']:.4f}"
        phase = "-" if row["omega"] == 0.0 else f"{row['worst_phase']:.2f}"
        shares, thrusters = row["_summary"]
        if row["binding"] != "thrusters":
            shares = f"{row['binding']} effort"
        lines.append(
            f"| {row['case']} | {row['omega']:.4g} | {amp} | {row['peak_speed']:.4f} | {phase} | {shares} | "
            f"{thrusters} | {row['max_joint_effort']:.2f} |"
        )
    return "\n".join(head + lines)


def _jsonable(result) -> dict:
    out = dict(result)
    out["rows"] = [{k: v for k, v in row.items() if not k.startswith("_")} for row in result["rows"]]
    return out


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        check_args(args)
        result = compute(args.scenario, args.omega, args.f_d, args.phases, args.tol)
    except UsageError as exc:
        return usage_error("physical_limit", exc)
    except Exception as exc:  # noqa: BLE001 - one line, not a traceback
        print(f"physical_limit: failed: {type(exc).__name__}: {_one_line(exc)}", file=sys.stderr)
        return EXIT_RUNTIME
    print(format_table(result))
    if args.json:
        try:
            with open(args.json, "w") as fh:
                json.dump(_jsonable(result), fh, indent=1)
                fh.write("\n")
        except OSError as exc:
            print(f"physical_limit: cannot write --json {args.json!r}: {exc.strerror}", file=sys.stderr)
            return EXIT_RUNTIME
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
