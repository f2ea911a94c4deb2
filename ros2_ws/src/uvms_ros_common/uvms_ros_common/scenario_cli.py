"""The scenario a command line asks for (no rclpy): its name or file, with --set overrides (and a duration)
applied and validated again, and the file that repeats it ("the scenario as run").

headless, run_graph and campaign take a scenario the same way; a problem is one UsageError line.
"""

from __future__ import annotations

from collections.abc import Mapping

import yaml

from uvms_scenario.scenario import Scenario, load_scenario, thaw
from uvms_scenario.schema import ScenarioError

from .cli import UsageError, one_line


def check_override_path(source: Mapping, key: str) -> None:
    """A dotted key must not pass through a value that is not a mapping (UsageError naming the value);
    a key into a new section is left to the schema validation (it names an unknown key)."""
    cur = source
    parts = key.split(".")
    for i, part in enumerate(parts[:-1]):
        if not isinstance(cur, dict) or part not in cur:
            return
        cur = cur[part]
        if not isinstance(cur, dict):
            raise UsageError(
                f"--set {key}: {'.'.join(parts[: i + 1])!r} is a value, not a section of the scenario"
            )


def make_scenario(name_or_path, overrides: Mapping, duration=None) -> Scenario:
    """Load, apply overrides (and a duration as the `duration` key), re-validate. UsageError if invalid."""
    try:
        scenario = load_scenario(name_or_path)
    except ScenarioError as exc:
        raise UsageError(f"scenario {name_or_path!r}: {one_line(exc)}") from None
    overrides = dict(overrides)
    if duration is not None:
        overrides["duration"] = float(duration)
    if not overrides:
        return scenario
    source = thaw(scenario.source)
    for key in overrides:
        check_override_path(source, key)
    try:
        return scenario.with_overrides(overrides)
    except ScenarioError as exc:
        what = ", ".join(f"{k}={v!r}" for k, v in overrides.items())
        raise UsageError(f"scenario {scenario.name!r} with {what}: {one_line(exc)}") from None


def scenario_yaml(scenario: Scenario, command_line: str) -> str:
    """The scenario as run, as a scenario file (loading it repeats the run's scenario exactly), headed by
    the command line that ran it."""
    head = (
        f"# Scenario as run by: {command_line}\n"
        f"# (loaded from {scenario.path or 'n/a'}; overrides applied, defaults filled, validated)\n"
    )
    return head + yaml.safe_dump(thaw(scenario.source), sort_keys=False, default_flow_style=None)
