"""Node parameters declared once: name, type (from the default), default, range, choices, list length
and description.

A node module lists its parameters as a tuple of ``Param``; ``declare_all`` declares them on the node
with typed descriptors (description, range, constraints, read-only) and validates the values
(``Param.check``: type, range, choices, list length, finite numbers), and ``render_help`` generates the
``--help`` text from the same tuple, so the two can never disagree. Every bad value is one
ParameterValueError naming the parameter (node_runtime: exit code 2). ``--params-file`` files are read
here too (parameter_files, read_parameter_file, parameter_file_problem): a file that cannot be read or
parsed, or that has no section for the node, is one line as well.

A parameter whose default is decided at start-up (for example a switch that defaults to the
scenario's value) has ``default_from`` set: a text for the help, and the value passed to
``declare_all`` in ``defaults``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from uvms_scenario.scenario import key_lines, read_text, yaml_syntax_error
from uvms_scenario.schema import ScenarioError


class ParameterValueError(ValueError):
    """A node parameter has a value outside its documented range or meaning."""


_ITEM_TYPES = {bool: "bool", int: "int", float: "double", str: "string"}
_KINDS = {"bool": "true or false", "int": "an integer", "double": "a number (double)", "string": "a string"}


@dataclass(frozen=True)
class Param:
    name: str
    default: object  # bool, int, float, str or a list of one of those
    description: str
    low: float | None = None
    high: float | None = None
    default_from: str = ""  # non-empty: the real default is given at start-up (help says from where)
    choices: tuple = ()  # a string parameter: the values it accepts (e.g. an enum's values)
    length: int | None = None  # a list parameter: exactly this many entries
    min_length: int = 0  # a list parameter: at least this many entries (0: an empty list is accepted)

    @property
    def is_list(self) -> bool:
        return isinstance(self.default, (list, tuple))

    @property
    def item_type(self) -> str:
        """bool, int, double or string: the type of the value, or of each entry of a list."""
        d = self.default
        if self.is_list:
            return _ITEM_TYPES[type(d[0])] if d else "string"
        if type(d) in _ITEM_TYPES:
            return _ITEM_TYPES[type(d)]
        raise TypeError(f"parameter {self.name}: unsupported default {d!r}")

    @property
    def type_name(self) -> str:
        return f"{self.item_type}[]" if self.is_list else self.item_type

    def constraints(self) -> str:
        """The choices and list length as text ('' if none): the descriptor's additional_constraints."""
        parts = []
        if self.choices:
            parts.append("one of " + ", ".join(self.choices))
        if self.length is not None:
            parts.append(f"{self.length} entries")
        elif self.is_list:
            parts.append(f"at least {self.min_length} entries" if self.min_length else "may be empty")
        return "; ".join(parts)

    def descriptor(self) -> ParameterDescriptor:
        # A double accepts an integer override (-p real_time_factor:=0): declared with dynamic typing,
        # then coerced and type-checked in declare_all (rclpy alone rejects the int).
        is_double = self.type_name == "double"
        desc = ParameterDescriptor(
            description=self.description,
            read_only=True,
            dynamic_typing=is_double,
            additional_constraints=self.constraints(),
        )
        if self.low is None and self.high is None or self.item_type == "bool" or self.is_list:
            return desc
        if self.item_type == "int":
            desc.integer_range = [
                IntegerRange(
                    from_value=int(self.low if self.low is not None else -(2**31)),
                    to_value=int(self.high if self.high is not None else 2**31 - 1),
                    step=0,
                )
            ]
        elif is_double:
            desc.floating_point_range = [
                FloatingPointRange(
                    from_value=float(self.low if self.low is not None else -1e300),
                    to_value=float(self.high if self.high is not None else 1e300),
                    step=0.0,
                )
            ]
        return desc

    def lenient_descriptor(self) -> ParameterDescriptor:
        """Any type, no range: declares a value rclpy refused, so that check() can say what is wrong."""
        return ParameterDescriptor(
            description=self.description,
            read_only=True,
            dynamic_typing=True,
            additional_constraints=self.constraints(),
        )

    def check(self, value):
        """The declared value, type-checked and coerced (an int for a double; None, what rclpy gives for
        an empty list, for []), inside [low, high], one of the choices, of the list length; else a
        one-line ParameterValueError naming the parameter."""
        if self.is_list:
            if value is None:  # -p name:=[] (rclpy has no type for an empty list)
                value = []
            if isinstance(value, str) or not isinstance(value, Sequence) and not hasattr(value, "tolist"):
                raise ParameterValueError(
                    f"parameter {self.name!r} must be a list ({self.type_name}), got {_shown(value)}"
                )
            value = [self._item(v, f"{self.name!r} entry {i}") for i, v in enumerate(list(value))]
            if self.length is not None and len(value) != self.length:
                raise ParameterValueError(
                    f"parameter {self.name!r} must have {self.length} entries, got {len(value)}: {value}"
                )
            if len(value) < self.min_length:
                raise ParameterValueError(
                    f"parameter {self.name!r} needs at least {self.min_length} entries, got {value}"
                )
            return value
        value = self._item(value, repr(self.name))
        if self.item_type in ("int", "double"):
            if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
                raise ParameterValueError(
                    f"parameter {self.name!r} = {value} outside [{self.low}, {self.high}]"
                )
        if self.choices and value not in self.choices:
            close = difflib.get_close_matches(str(value), self.choices, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ParameterValueError(
                f"parameter {self.name!r} = {value!r}: expected one of {', '.join(self.choices)}{hint}"
            )
        return value

    def _item(self, v, what: str):
        kind = self.item_type
        if kind == "double":
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ParameterValueError(f"parameter {what} must be a number (double), got {_shown(v)}")
            if not math.isfinite(v):
                raise ParameterValueError(f"parameter {what} must be a finite number, got {v}")
            return float(v)
        ok = isinstance(v, bool) if kind == "bool" else isinstance(v, {"int": int, "string": str}[kind])
        if not ok or kind == "int" and isinstance(v, bool):
            raise ParameterValueError(f"parameter {what} must be {_KINDS[kind]}, got {_shown(v)}")
        return v


def _shown(v) -> str:
    if v is None:
        return "no value"
    kind = {bool: "bool", int: "integer", float: "double", str: "string"}.get(type(v), type(v).__name__)
    return f"{kind} {v!r}"


def declare_all(node, params, defaults=None) -> dict:
    """Declare every Param on ``node``; returns {name: value}. ``defaults`` fills default_from params.
    ParameterValueError (one line, naming the parameter) for a value Param.check refuses."""
    defaults = dict(defaults or {})
    values = {}
    for p in params:
        default = defaults.get(p.name, p.default)
        try:
            value = node.declare_parameter(p.name, default, p.descriptor()).value
        except (InvalidParameterTypeException, InvalidParameterValueException):
            # rclpy refused the type or range; declared as given, check() names what is wrong (or, for an
            # integer list given to a double list, accepts it as a double scalar accepts an integer)
            value = node.declare_parameter(p.name, default, p.lenient_descriptor()).value
        values[p.name] = p.check(value)
    return values


# ------------------------------------------------------------------------------ --params-file files
def parameter_files(argv) -> list[str]:
    """The FILE of every ``--params-file FILE`` in the --ros-args sections of argv (pure)."""
    files, in_ros_args = [], False
    for i, arg in enumerate(argv):
        if arg == "--ros-args":
            in_ros_args = True
        elif arg == "--":
            in_ros_args = False
        elif in_ros_args and arg == "--params-file" and i + 1 < len(argv):
            files.append(argv[i + 1])
    return files


def read_parameter_file(path: str) -> dict:
    """{node name pattern: {parameter: value}} of a ROS 2 parameters file; ParameterValueError with one
    'FILE[:LINE]: ...' line if it cannot be read, is not YAML, or is not 'NODE: {ros__parameters: {...}}'."""
    try:
        text = read_text(path)
    except ScenarioError as exc:
        raise ParameterValueError(f"--params-file {exc}") from None
    try:
        raw = yaml.safe_load(text)
        lines = key_lines(text) if isinstance(raw, Mapping) else {}
    except yaml.YAMLError as exc:
        raise ParameterValueError(f"--params-file {yaml_syntax_error(path, exc)}") from None
    if not isinstance(raw, Mapping) or not raw:
        raise ParameterValueError(
            f"--params-file {path}: expected a mapping 'NODE_NAME: {{ros__parameters: {{NAME: VALUE}}}}'"
        )
    out = {}
    for node, section in raw.items():
        params = section.get("ros__parameters") if isinstance(section, Mapping) else None
        if not isinstance(node, str) or not isinstance(params, Mapping):
            where = f"{path}:{lines[str(node)]}" if str(node) in lines else path
            raise ParameterValueError(
                f"--params-file {where}: section {node!r} must be {{ros__parameters: {{NAME: VALUE, ...}}}}"
            )
        out[node] = dict(_flattened(params))
        for name, value in out[node].items():
            kinds = {type(v) for v in value} if isinstance(value, list) else set()
            if len(kinds) > 1:  # rcl refuses the whole file ("Sequence should be of same type")
                dotted = f"{node}.ros__parameters.{name}"
                where = f"{path}:{lines[dotted]}" if dotted in lines else path
                raise ParameterValueError(
                    f"--params-file {where}: parameter {name!r}: a list holds values of one type, got "
                    f"{value!r}"
                )
    return out


def _flattened(params: Mapping, prefix: str = ""):
    """Nested parameter mappings as dotted names, as rcl reads them."""
    for k, v in params.items():
        if isinstance(v, Mapping):
            yield from _flattened(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def node_pattern_matches(pattern: str, fully_qualified_name: str) -> bool:
    """A params-file section name against a node's name, as rcl matches them: '/**' any number of
    namespace tokens (also none), '*' exactly one token; a name without a leading '/' is absolute."""
    pat = [t for t in ("/" + pattern.lstrip("/")).split("/")[1:]]
    name = fully_qualified_name.strip("/").split("/")

    def match(i, j):
        if i == len(pat):
            return j == len(name)
        if pat[i] == "**":
            return any(match(i + 1, k) for k in range(j, len(name) + 1))
        return j < len(name) and pat[i] in ("*", name[j]) and match(i + 1, j + 1)

    return match(0, 0)


def parameter_file_problem(path: str, sections: Mapping, fully_qualified_name: str, declared) -> str | None:
    """None if the file gives this node parameters it has, else the one-line problem: no section applies
    to the node (a file for another node), or a section named for this node alone sets a parameter it
    does not declare (a misspelt name; '/**' sections may hold other nodes' parameters)."""
    applying = [k for k in sections if node_pattern_matches(k, fully_qualified_name)]
    if not applying:
        return (
            f"--params-file {path}: no section for node {fully_qualified_name} (the file has "
            f"{', '.join(map(str, sections))}; name the node, e.g. {fully_qualified_name}:, or /**:)"
        )
    declared = sorted(declared)
    for k in applying:
        if "*" in k:
            continue
        for name in sections[k]:
            if name not in declared:
                close = difflib.get_close_matches(name, declared, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                return f"--params-file {path}: {k}: {fully_qualified_name} has no parameter {name!r}{hint}"
    return None


def format_default(p: Param) -> str:
    """The default as the help and the parameter docs show it."""
    if p.default_from:
        return p.default_from
    d = p.default
    if isinstance(d, bool):
        return "true" if d else "false"
    if isinstance(d, str):
        return f'"{d}"'
    if isinstance(d, (list, tuple)):
        return "[" + ", ".join(str(v) for v in d) + "]"
    return f"{d:g}" if isinstance(d, float) else str(d)


def format_range(p: Param) -> str:
    """'[lo, hi]' of a number parameter, '' without a range."""
    if p.low is None and p.high is None:
        return ""
    lo = "-inf" if p.low is None else f"{p.low:g}"
    hi = "inf" if p.high is None else f"{p.high:g}"
    return f"[{lo}, {hi}]"


def parameters_help(params) -> str:
    """One block per parameter: 'name (type, default) [range]' then its description, indented."""
    lines = []
    for p in params:
        rng = format_range(p)
        extra = f" [{p.constraints()}]" if p.constraints() else ""
        lines.append(f"  {p.name} ({p.type_name}, {format_default(p)}){' ' + rng if rng else ''}{extra}")
        lines.append(f"      {p.description}")
    return "\n".join(lines)


def render_help(
    prog: str, summary: str, params, subscribes=(), publishes=(), notes: str = "", options: str = ""
) -> str:
    """The --help text of a node: usage (with the node's own ``options``, if any), summary, topics, the
    parameter table, notes."""
    usage = f"usage: {prog} [--help]{' ' + options if options else ''} [--ros-args -p NAME:=VALUE ...]"
    out = [usage, "", summary.strip(), ""]
    if subscribes:
        out += ["subscribes:", *(f"  {t}" for t in subscribes)]
    if publishes:
        out += ["publishes:", *(f"  {t}" for t in publishes)]
    out += ["", "parameters (read-only, set with --ros-args -p NAME:=VALUE):", parameters_help(params)]
    if notes:
        out += ["", notes.strip()]
    out += [
        "",
        "exit codes: 0 clean stop (Ctrl-C, SIGTERM, end of run), 1 runtime failure, "
        "2 invalid parameter or scenario",
    ]
    return "\n".join(out) + "\n"


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("<", "&lt;").replace("\n", " ")


def parameters_markdown(node: str, params) -> str:
    """One node's parameter table in Markdown: name, type, default, range / choices / length, description
    (tools/gen_parameter_docs.py writes docs/parameters.md from every node's table)."""
    rows = [
        f"## {node}",
        "",
        "| name | type | default | range / choices / length | description |",
        "| --- | --- | --- | --- | --- |",
    ]
    for p in params:
        limits = "; ".join(x for x in (format_range(p), p.constraints()) if x)
        default = format_default(p) if p.default_from else f"`{format_default(p)}`"
        cells = (f"`{p.name}`", p.type_name, _cell(default), _cell(limits) or "-", _cell(p.description))
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"
