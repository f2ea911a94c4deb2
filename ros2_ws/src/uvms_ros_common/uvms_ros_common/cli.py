"""The command-line conventions every tool of the workspace shares (no rclpy here).

One usage error, printed one way: a tool raises UsageError('MESSAGE') for a bad command line (or an
argument that names something invalid: a scenario, a spec, a directory) and its main() returns
usage_error(PROG, exc), which prints one line `PROG: error: MESSAGE` on stderr and gives exit code 2.
ArgumentParser is argparse's parser raising UsageError instead of printing a usage block.

Two syntaxes for the project's own settings, parsed here once (ROS parameters are NAME:=VALUE, after
--ros-args -p or in run_graph's --sim-param / --ctrl-param):
  --set KEY=VALUE            a dotted scenario key, VALUE parsed as YAML      parse_overrides
  --switch NAME=true|false   an ablation switch of the table the caller names  parse_switches
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Mapping, Sequence

import yaml

EXIT_USAGE = 2


class UsageError(Exception):
    """Bad command line: one line on stderr (`PROG: error: MESSAGE`), exit code 2."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: a parse error raises UsageError('MESSAGE (see PROG --help)')
    (subcommand parsers, made with parser_class = this class by default, name their own PROG)."""

    def error(self, message):
        raise UsageError(f"{message} (see {self.prog} --help)")


def usage_error(prog: str, exc: BaseException) -> int:
    """Print `PROG: error: MESSAGE` (one line) on stderr; return EXIT_USAGE."""
    print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
    return EXIT_USAGE


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (white space folded), else its type's name."""
    return " ".join(str(exc).split()) or type(exc).__name__


def parse_overrides(items: Iterable[str]) -> dict:
    """['a.b=VALUE', ...] -> {'a.b': the YAML value}; UsageError on a malformed item."""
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


def parse_switches(
    items: Iterable[str], known: Sequence[str], elsewhere: Mapping[str, str] | None = None
) -> dict:
    """['NAME=true|false', ...] -> {NAME: bool}, NAME one of `known` (later items win); UsageError for
    NAME:=VALUE (a ROS parameter's syntax), an unknown NAME or a value other than true / false.

    elsewhere: {NAME: how to set it instead}, for a switch of the table this tool cannot set (appended to
    the unknown-switch message)."""
    out = {}
    for item in items:
        if ":=" in item:
            raise UsageError(
                f"--switch {item!r}: expected NAME=true|false (NAME:=VALUE is for ROS parameters: "
                "run_graph --ctrl-param)"
            )
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip().lower()
        if name not in known:
            hint = f" ({elsewhere[name]})" if elsewhere and name in elsewhere else ""
            raise UsageError(f"--switch {item!r}: unknown switch {name!r}; known: {', '.join(known)}{hint}")
        if not sep or value not in ("true", "false"):
            raise UsageError(f"--switch {item!r}: expected {name}=true or {name}=false")
        out[name] = value == "true"
    return out
