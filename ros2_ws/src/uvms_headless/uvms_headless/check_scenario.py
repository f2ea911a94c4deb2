"""check_scenario FILE...: validate scenario files before a run, one line per file.

Every check a run would make before its first step: the schema (types, ranges, unknown keys with a
did-you-mean), the paper's conditions over the whole f_d profile, the stiffness interval, and, on the
assembled models, the initial errors and the disturbance bound against the scenario's own current.
"""

import argparse
import sys

from uvms_ros_common.cli import ArgumentParser, UsageError, usage_error
from uvms_scenario.assembly import assemble
from uvms_scenario.scenario import load_scenario
from uvms_scenario.schema import ScenarioError


def check(path) -> str | None:
    """None if the file is valid, else the one-line reason (with FILE:LINE where the key is known)."""
    return checked(path)[1]


def checked(path) -> tuple[str | None, str | None]:
    """(scenario name, None) if the file is valid, else (None, the one-line reason)."""
    try:
        scenario = load_scenario(path)
        assemble(scenario)
    except ScenarioError as exc:
        return None, str(exc)
    return scenario.name, None


def build_parser() -> argparse.ArgumentParser:
    return ArgumentParser(
        prog="check_scenario",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  check_scenario ros2_ws/src/uvms_scenario/scenarios/*.yaml\n"
        "  check_scenario paper\n"
        "output: 'OK <name>' (stdout) or the reason (stderr), one line per file\n"
        "exit codes: 0 every file valid, 2 at least one invalid (or bad usage)",
    )


def main(argv=None) -> int:
    parser = build_parser()
    parser.add_argument(
        "files", nargs="+", metavar="FILE", help="scenario YAML path or installed scenario name"
    )
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        return usage_error("check_scenario", exc)
    bad = 0
    for path in args.files:
        name, problem = checked(path)
        if problem is None:
            print(f"OK {name}")
        else:
            bad += 1
            print(problem, file=sys.stderr)
    return 2 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
