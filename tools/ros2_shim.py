#!/usr/bin/env python3
"""ros2: a small stand-in for ros2cli in this project's venv (ROS 2 from PyPI wheels has no `ros2`
command), so that the same commands work here and on a full ROS 2 Jazzy install.

`make venv` installs it as .venv/bin/ros2 and nowhere else: on a full install the real ros2cli is
the `ros2` on PATH and this file is never used (and if both are on PATH, this one hands every
command over to the real one). It does what ros2cli does, with its output formats,
for the few verbs the project's instructions use, and refuses every other one in one line:

  ros2 run PKG EXE [ARGS...]     start install/<PKG>/lib/<PKG>/<EXE> (ament index), as ros2 run
  ros2 pkg executables [PKG]     'PKG EXE' per line
  ros2 topic list [-t]           one topic per line; -t adds the type, [pkg/msg/Type]
  ros2 topic echo TOPIC [--once] each message as YAML, then '---'
  ros2 topic hz TOPIC [-w N]     'average rate: ...' once a second, as ros2cli

Run it in the project environment (source the venv and ros2_ws/install/setup.bash, or
tools/with_env ros2 ...); like ros2cli it finds packages through AMENT_PREFIX_PATH.
"""

import math
import os
import sys
import time

PROG = "ros2"
FULL = "install ROS 2 Jazzy for the full ros2 command (ros2cli)"
SUPPORTED = "run, pkg executables, topic list | echo | hz"
DISCOVERY_S = 1.0  # topic list answers once the graph has not changed for this long (s) ...
DISCOVERY_MAX_S = 6.0  # ... or after this long with no other node in the domain (Fast DDS: 3 s announcements)
HZ_WINDOW = 10000  # ros2cli's default window

USAGE = f"""\
usage: ros2 COMMAND ...   (this venv's stand-in for ros2cli: {SUPPORTED})

  ros2 run PKG EXE [ARGS...]      run an executable of a package (exactly what ros2 run starts)
  ros2 pkg executables [PKG]      list the executables of every package (or of PKG): 'PKG EXE'
  ros2 topic list [-t]            list the graph's topics; -t: with their types
  ros2 topic echo TOPIC [--once]  print each message as YAML followed by '---'; --once: one, then exit
  ros2 topic hz TOPIC [-w N]      print the receive rate once a second (window N messages)

Every other command is refused in one line: {FULL}. On a full install the real ros2cli is
used: this file is only in .venv/bin, and when a ros2 is on PATH outside it, it hands over to that one.

exit codes: 0 success (Ctrl-C ends echo and hz with 0), 1 package, executable or topic not found,
            2 bad usage or a command this stand-in does not support
"""


class Usage(Exception):
    """Bad command line or an unsupported command: one line on stderr, exit code 2."""


class NotFound(Exception):
    """A package, executable or topic that does not exist: one line on stderr, exit code 1."""


# --------------------------------------------------------------------------- pure: formats and numbers


def _plain(value, limit=128):
    """A message field as plain Python data, as rosidl_runtime_py's message_to_ordereddict gives it
    to ros2cli's echo (strings and arrays longer than ``limit`` cut, with '...')."""
    if hasattr(value, "get_fields_and_field_types"):
        return {name: _plain(getattr(value, name), limit) for name in value.get_fields_and_field_types()}
    if isinstance(value, (bytes, bytearray)):
        value = list(value)
    if isinstance(value, str):
        return value if len(value) <= limit else value[:limit] + "..."
    if hasattr(value, "tolist"):  # numpy arrays (fixed-size numeric fields)
        value = value.tolist()
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        items = [_plain(v, limit) for v in list(value)[:limit]]
        return items + ["..."] if len(value) > limit else items
    return value


def message_to_yaml(msg):
    """The YAML ros2cli's `topic echo` prints for one message (block style, fields in order)."""
    import yaml

    return yaml.safe_dump(_plain(msg), sort_keys=False, default_flow_style=False, width=sys.maxsize)


def hz_report(receive_times):
    """ros2cli's `topic hz` report of a window of receive times (s), or None under two messages
    (window = the number of intervals, population std dev, as ros2topic's hz)."""
    if len(receive_times) < 2:
        return None
    gaps = [b - a for a, b in zip(receive_times, receive_times[1:])]
    mean = sum(gaps) / len(gaps)
    std = math.sqrt(sum((g - mean) ** 2 for g in gaps) / len(gaps))
    rate = 1.0 / mean if mean > 0 else 0.0
    return (
        f"average rate: {rate:.3f}\n\tmin: {min(gaps):.3f}s max: {max(gaps):.3f}s std dev: {std:.5f}s "
        f"window: {len(gaps)}"
    )


def parse(argv):
    """(verb, options) of a command line; Usage for anything this stand-in does not do."""
    if not argv or argv[0] in ("-h", "--help"):
        return "help", {}
    cmd, rest = argv[0], argv[1:]
    if cmd == "run":
        if rest[:1] in (["-h"], ["--help"]):
            return "help", {}
        if len(rest) < 2 or rest[0].startswith("-"):
            raise Usage("ros2 run: expected PKG EXE [ARGS...]")
        return "run", {"package": rest[0], "executable": rest[1], "args": rest[2:]}
    if cmd == "pkg" and rest[:1] == ["executables"]:
        extra = rest[1:]
        if len(extra) > 1 or any(a.startswith("-") for a in extra):
            raise Usage("ros2 pkg executables: expected [PKG]")
        return "executables", {"package": extra[0] if extra else None}
    if cmd == "topic" and rest[:1] == ["list"]:
        extra = [a for a in rest[1:] if a not in ("-t", "--show-types")]
        if extra:
            raise Usage(f"ros2 topic list: unsupported argument {extra[0]!r} (supported: -t)")
        return "list", {"types": len(rest) > 1}
    if cmd == "topic" and rest[:1] in (["echo"], ["hz"]):
        verb, opts, args = rest[0], {"once": False, "window": HZ_WINDOW}, list(rest[1:])
        topic = None
        while args:
            a = args.pop(0)
            if verb == "echo" and a == "--once":
                opts["once"] = True
            elif verb == "hz" and a in ("-w", "--window") and args and args[0].isdigit():
                opts["window"] = max(2, int(args.pop(0)))
            elif not a.startswith("-") and topic is None:
                topic = a
            else:
                raise Usage(f"ros2 topic {verb}: unsupported argument {a!r}")
        if topic is None:
            raise Usage(f"ros2 topic {verb}: expected a TOPIC")
        opts["topic"] = topic if topic.startswith("/") else "/" + topic
        return verb, opts
    shown = " ".join(argv[:2]) if cmd in ("pkg", "topic") and rest else cmd
    raise Usage(f"'{shown}' is not supported by this venv stand-in (supported: {SUPPORTED}); {FULL}")


# --------------------------------------------------------------------------------------------- shell


def package_executables(package=None):
    """{package: [executable, ...]} from the ament index (what ros2 pkg executables lists)."""
    from ament_index_python.packages import get_packages_with_prefixes

    prefixes = get_packages_with_prefixes()
    if package is not None:
        if package not in prefixes:
            raise NotFound(f"Package '{package}' not found")
        prefixes = {package: prefixes[package]}
    out = {}
    for pkg, prefix in sorted(prefixes.items()):
        lib = os.path.join(prefix, "lib", pkg)
        if os.path.isdir(lib):
            exes = sorted(
                f
                for f in os.listdir(lib)
                if os.path.isfile(os.path.join(lib, f)) and os.access(os.path.join(lib, f), os.X_OK)
            )
            if exes:
                out[pkg] = exes
    return out


def run(package, executable, args):
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise NotFound(f"Package '{package}' not found") from None
    path = os.path.join(prefix, "lib", package, executable)
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        raise NotFound(f"No executable found: '{executable}' in package '{package}'")
    os.execv(path, [path, *args])  # the node gets the terminal and Ctrl-C directly


def with_node(body):
    """Run body(node) in a short-lived rclpy node; Ctrl-C ends it cleanly (exit 0)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=[])
    node = rclpy.create_node(f"ros2cli_shim_{os.getpid()}", start_parameter_services=False)
    try:
        return body(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def spin_for(node, seconds):
    import rclpy

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=min(0.1, max(0.0, end - time.monotonic())))


def discover(node):
    """The graph's [(topic, types)] once discovery has settled: after the first other participant's node
    has appeared, spin until neither the nodes nor the topics have changed for DISCOVERY_S; with nobody
    else in the domain, give up after DISCOVERY_MAX_S. ros2cli asks its daemon, which has listened all
    along. A fresh participant sees its peers after 0.05-3 s (measured here: Fast DDS answers a new
    participant's announcements or announces itself every 3 s), and its own two topics (/rosout,
    /parameter_events) stay unchanged for a second before that, so "stable for a second" alone answered
    with those two while a graph was running (2 of 3 calls)."""
    start = time.monotonic()
    own = (node.get_name(), node.get_namespace())
    last, changed = None, start
    while time.monotonic() - start < DISCOVERY_MAX_S:
        spin_for(node, 0.1)
        nodes = sorted(n for n in node.get_node_names_and_namespaces() if n != own)
        graph = (nodes, sorted(node.get_topic_names_and_types()))
        if graph != last:
            last, changed = graph, time.monotonic()
        if nodes and time.monotonic() - changed >= DISCOVERY_S:
            break
    return last[1] if last else []


def topic_list(node, types):
    for name, type_names in discover(node):
        print(f"{name} [{', '.join(type_names)}]" if types else name)
    return 0


def subscribe(node, topic, callback, raw=False):
    """Subscribe to TOPIC once it has a publisher (its type from the graph, QoS matched to it)."""
    import importlib

    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    print_waiting = time.monotonic() + DISCOVERY_S * 5
    while True:
        types = dict(node.get_topic_names_and_types()).get(topic)
        infos = node.get_publishers_info_by_topic(topic)
        if types and infos:
            break
        if print_waiting is not None and time.monotonic() > print_waiting:
            print(
                f"WARNING: topic [{topic}] does not appear to be published yet", file=sys.stderr, flush=True
            )
            print_waiting = None
        rclpy.spin_once(node, timeout_sec=0.1)
    if len(types) != 1:
        raise NotFound(f"topic {topic} has several types: {types}")
    pkg, kind, name = types[0].split("/")
    msg_class = getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    qos = QoSProfile(
        depth=10,
        reliability=(
            ReliabilityPolicy.BEST_EFFORT
            if any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in infos)
            else ReliabilityPolicy.RELIABLE
        ),
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL
            if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            else DurabilityPolicy.VOLATILE
        ),
    )
    return node.create_subscription(msg_class, topic, callback, qos, raw=raw)


def topic_echo(node, topic, once):
    import rclpy

    seen = []

    def show(msg):
        print(message_to_yaml(msg) + "---", flush=True)
        seen.append(1)

    subscribe(node, topic, show)
    while not (once and seen):
        rclpy.spin_once(node, timeout_sec=0.1)
    return 0


def topic_hz(node, topic, window):
    import collections

    import rclpy

    times = collections.deque(maxlen=window + 1)
    received = [0]

    def on_message(_):
        times.append(time.monotonic())
        received[0] += 1

    subscribe(node, topic, on_message, raw=True)
    next_print, printed = time.monotonic() + 1.0, 0
    while True:
        rclpy.spin_once(node, timeout_sec=0.1)
        if time.monotonic() >= next_print:
            next_print += 1.0
            report = hz_report(list(times))
            if report and received[0] != printed:  # as ros2cli: nothing when no new message came
                printed = received[0]
                print(report, flush=True)


def real_ros2(path=None, own_dir=None):
    """The first `ros2` on PATH outside this venv's bin directory (a full install's ros2cli), or None."""
    own = os.path.realpath(own_dir or os.path.dirname(sys.executable))
    for entry in (os.environ.get("PATH", "") if path is None else path).split(os.pathsep):
        candidate = os.path.join(entry, "ros2")
        if entry and os.path.realpath(entry) != own and os.access(candidate, os.X_OK):
            return candidate
    return None


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    real = real_ros2()
    if real:  # a full install's ros2cli is on PATH too: it does everything, this stand-in steps aside
        os.execv(real, [real, *argv])
    try:
        verb, o = parse(argv)
        if verb == "help":
            print(USAGE, end="")
            return 0
        if verb == "run":
            return run(o["package"], o["executable"], o["args"])
        if verb == "executables":
            for pkg, exes in package_executables(o["package"]).items():
                for exe in exes:
                    print(f"{pkg} {exe}")
            return 0
        if verb == "list":
            return with_node(lambda node: topic_list(node, o["types"]))
        if verb == "echo":
            return with_node(lambda node: topic_echo(node, o["topic"], o["once"]))
        return with_node(lambda node: topic_hz(node, o["topic"], o["window"]))
    except Usage as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    except NotFound as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # ros2 topic echo ... | head
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
