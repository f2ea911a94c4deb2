"""Node parameters declared once: name, type (from the default), default, range and description.

A node module lists its parameters as a tuple of ``Param``; ``declare_all`` declares them on the node
with typed descriptors (description, range, read-only) and validates the values, and ``render_help``
generates the ``--help`` text from the same tuple, so the two can never disagree.

A parameter whose default is decided at start-up (for example a switch that defaults to the
scenario's value) has ``default_from`` set: a text for the help, and the value passed to
``declare_all`` in ``defaults``.
"""

from __future__ import annotations

from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


class ParameterValueError(ValueError):
    """A node parameter has a value outside its documented range or meaning."""


@dataclass(frozen=True)
class Param:
    name: str
    default: object  # bool, int, float, str or a list of one of those
    description: str
    low: float | None = None
    high: float | None = None
    default_from: str = ""  # non-empty: the real default is given at start-up (help says from where)

    @property
    def type_name(self) -> str:
        d = self.default
        if isinstance(d, bool):
            return "bool"
        if isinstance(d, int):
            return "int"
        if isinstance(d, float):
            return "double"
        if isinstance(d, str):
            return "string"
        if isinstance(d, (list, tuple)):
            inner = {bool: "bool", int: "int", float: "double", str: "string"}[type(d[0])] if d else "string"
            return f"{inner}[]"
        raise TypeError(f"parameter {self.name}: unsupported default {d!r}")

    def descriptor(self) -> ParameterDescriptor:
        # A double accepts an integer override (-p real_time_factor:=0): declared with dynamic typing,
        # then coerced and type-checked in declare_all (rclpy alone rejects the int).
        is_double = isinstance(self.default, float)
        desc = ParameterDescriptor(description=self.description, read_only=True, dynamic_typing=is_double)
        if self.low is None and self.high is None or isinstance(self.default, bool):
            return desc
        if isinstance(self.default, int):
            desc.integer_range = [
                IntegerRange(
                    from_value=int(self.low if self.low is not None else -(2**31)),
                    to_value=int(self.high if self.high is not None else 2**31 - 1),
                    step=0,
                )
            ]
        elif isinstance(self.default, float):
            desc.floating_point_range = [
                FloatingPointRange(
                    from_value=float(self.low if self.low is not None else -1e300),
                    to_value=float(self.high if self.high is not None else 1e300),
                    step=0.0,
                )
            ]
        return desc

    def check(self, value):
        """Validate a declared value against [low, high]; returns it or raises ParameterValueError."""
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
                raise ParameterValueError(
                    f"parameter {self.name!r} = {value} outside [{self.low}, {self.high}]"
                )
        return value


def declare_all(node, params, defaults=None) -> dict:
    """Declare every Param on ``node``; returns {name: value}. ``defaults`` fills default_from params."""
    defaults = dict(defaults or {})
    values = {}
    for p in params:
        default = defaults.get(p.name, p.default)
        try:
            value = node.declare_parameter(p.name, default, p.descriptor()).value
        except Exception as exc:  # rclpy raises several types for out-of-range / wrong-type overrides
            raise ParameterValueError(f"parameter {p.name!r}: {exc}") from None
        if isinstance(p.default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterValueError(f"parameter {p.name!r} must be a number (double), got {value!r}")
            value = float(value)
        values[p.name] = p.check(value)
    return values


def _format_default(p: Param) -> str:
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


def _format_range(p: Param) -> str:
    if p.low is None and p.high is None:
        return ""
    lo = "-inf" if p.low is None else f"{p.low:g}"
    hi = "inf" if p.high is None else f"{p.high:g}"
    return f" [{lo}, {hi}]"


def parameters_help(params) -> str:
    """One block per parameter: 'name (type, default) [range]' then its description, indented."""
    lines = []
    for p in params:
        lines.append(f"  {p.name} ({p.type_name}, {_format_default(p)}){_format_range(p)}")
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
