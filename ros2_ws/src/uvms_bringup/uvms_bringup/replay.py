"""replay BAG: republish recorded plant topics into a live ROS 2 graph with their original timing.

Messages are published as the raw CDR bytes stored in the bag (rclpy Publisher.publish(bytes) ->
publish_raw), on publishers of the recorded type, so they are bit-identical to the recording. Timing:
message k is published at wall time start + (log_time_k - log_time_0) / rate (bag log times, i.e. when the
recorder received it). Topics keep the absolute names they have in the bag (a relative --topics name is
resolved in the bag's namespace). /clock is republished like any other topic, so nodes started with
use_sim_time:=true follow the recorded sim time. QoS: reliable, keep-last 100 (as the controllers).
Ctrl-C / SIGTERM stop it cleanly (exit 0, no traceback). Arguments after --ros-args are ROS arguments
of the replay node (rclpy.init), e.g. -r __node:=NAME, -r __ns:=/NS, -r /uvms/wrench:=/other/wrench.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import time

import numpy as np
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args

from uvms_analysis.bagio import BagError, open_bag
from uvms_ros_common.cli import ArgumentParser, UsageError, usage_error
from uvms_ros_common.topics import CLOCK, DEFAULT_NAMESPACE, PLANT_TOPICS, absolute


def due_times_s(log_ns, rate: float, start_s: float = 0.0) -> np.ndarray:
    """Wall-clock offsets (s from replay start) at which each message is published (pure).

    Messages before start_s (bag time from the first message) get negative offsets (skipped by caller).
    """
    t = np.asarray(log_ns, dtype=np.int64)
    if t.size == 0:
        return np.zeros(0)
    return ((t - t[0]).astype(float) * 1e-9 - start_s) / rate


def message_class(msgtype: str):
    """'pkg/msg/Name' -> the rclpy message class (raises BagError if the package is not importable)."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError) as exc:
        raise BagError(
            f"message type {msgtype} is not available in this ROS environment ({exc}); "
            "source the workspace (tools/with_env)"
        ) from exc


def parse_topics(values, available, namespace=DEFAULT_NAMESPACE) -> list:
    """Topics to replay from --topics (space and/or comma separated); default: the plant topics present,
    as named in the bag (its namespace; /clock global, or NS/clock from a run_graph --private-clock run)."""
    if not values:
        private_clock = absolute("clock", namespace)
        names = [absolute(t, namespace) for t in PLANT_TOPICS]  # PLANT_TOPICS[0] is CLOCK
        if names[0] == CLOCK and CLOCK not in available and private_clock in available:
            names[0] = private_clock
        return [t for t in names if t in available]
    out = []
    for v in values:
        out += [x.strip() for x in v.split(",") if x.strip()]
    return out


def build_parser() -> ArgumentParser:
    p = ArgumentParser(
        prog="replay",
        description="Republish the recorded plant topics of a bag (/clock, /uvms/odom, /uvms/joint_states, "
        "/uvms/wrench, /uvms/contact_true by default) into the live graph with their original "
        "timing, scaled by --rate, as the recorded raw CDR messages.",
        usage="replay [-h] [--rate FACTOR] [--topics TOPIC [TOPIC ...]] [--start S] [--wait S] [--quiet] BAG "
        "[--ros-args ...]",
        epilog="examples:\n  replay bags/20250101-120000_paper\n  replay bags/run --rate 0.5\n"
        "  replay bags/run --topics /clock /uvms/wrench --start 10 --wait 5\n"
        "  replay bags/run --ros-args -r __node:=replay2 -r /uvms/wrench:=/test/wrench\n"
        "ROS arguments (remappings, node name, namespace, log level) follow --ros-args, as for any node.\n"
        "exit codes: 0 done or interrupted (Ctrl-C), 1 unreadable bag / topic not in the bag, 2 bad usage",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("bag", metavar="BAG", help="rosbag2 directory")
    p.add_argument(
        "--rate",
        type=float,
        default=1.0,
        metavar="FACTOR",
        help="playback speed factor (2 = twice as fast; default 1)",
    )
    p.add_argument(
        "--topics",
        nargs="+",
        metavar="TOPIC",
        default=None,
        help="topics to republish (default: the plant topics present in the bag)",
    )
    p.add_argument(
        "--start", type=float, default=0.0, metavar="S", help="skip the first S seconds of the bag (log time)"
    )
    p.add_argument(
        "--wait",
        type=float,
        default=1.0,
        metavar="S",
        help="discovery wait before the first message: start after S seconds, or as soon as every "
        "selected topic has a matched subscriber (default 1)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress output")
    return p


class _Stop(BaseException):
    """SIGTERM: stop as on Ctrl-C. A BaseException, as KeyboardInterrupt: raised wherever the main thread
    is, also inside Bag.iter_raw, whose `except Exception` would report it as an unreadable bag."""


def main(argv=None) -> int:
    try:
        return _main(argv)
    except (KeyboardInterrupt, _Stop):  # Ctrl-C before playback started (imports, rclpy.init, discovery)
        print("replay: interrupted before playback")
        return 0


def _first_line(exc) -> str:
    """rcl's message without its source locations ('..., at /project/src/rcl/...')."""
    return " ".join(str(exc).split(", at /")[0].split())


def split_ros_args(argv) -> tuple[list, list]:
    """(the tool's own arguments, the argv for rclpy.init) of a command line: ROS arguments are the ones
    after --ros-args (up to a --), as for any ROS 2 executable."""
    argv = list(argv)
    return remove_ros_args(["replay", *argv])[1:], ["replay", *argv]


def _main(argv=None) -> int:
    parser = build_parser()
    try:
        own, ros_argv = split_ros_args(sys.argv[1:] if argv is None else argv)
    except Exception as exc:  # rclpy's RCLInvalidROSArgsError: a bad --ros-args section
        print(f"replay: error: invalid ROS arguments ({_first_line(exc)})", file=sys.stderr)
        return 2
    try:
        args = parser.parse_args(own)
        if not (args.rate > 0 and np.isfinite(args.rate)):
            raise UsageError("--rate must be a positive number")
        if args.start < 0:
            raise UsageError("--start must be >= 0")
        if args.wait < 0:
            raise UsageError("--wait must be >= 0")
    except UsageError as exc:
        return usage_error("replay", exc)
    args.ros_argv = ros_argv
    try:
        bag = open_bag(args.bag)
    except BagError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 1
    with bag:
        topics = [bag.name(t) for t in parse_topics(args.topics, bag.topic_types, bag.namespace)]
        missing = [t for t in topics if not bag.has(t)]
        if missing or not topics:
            print(
                f"replay: error: {bag.path}: topic(s) not in the bag: "
                f"{', '.join(missing) or '(none selected)'}; "
                f"present: {', '.join(sorted(bag.topic_types))}",
                file=sys.stderr,
            )
            return 1
        try:
            classes = {t: message_class(bag.topic_types[t]) for t in topics}
        except BagError as exc:
            print(f"replay: error: {exc}", file=sys.stderr)
            return 1
        return _run(bag, topics, classes, args)


def _run(bag, topics, classes, args) -> int:
    def on_term(signum, frame):
        raise _Stop()

    old = signal.signal(signal.SIGTERM, on_term)
    n_pub = 0
    first_log = None
    node = None
    try:
        try:
            rclpy.init(args=args.ros_argv)
        except Exception as exc:  # rclpy's RCLInvalidROSArgsError and kin: a bad --ros-args section
            print(f"replay: error: invalid ROS arguments ({_first_line(exc)})", file=sys.stderr)
            return 2
        node = rclpy.create_node("uvms_replay")
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        pubs = {t: node.create_publisher(classes[t], t, qos) for t in topics}
        wait_until = time.monotonic() + args.wait  # let discovery match subscribers first
        while time.monotonic() < wait_until and not all(
            p.get_subscription_count() > 0 for p in pubs.values()
        ):
            time.sleep(0.05)
        if not args.quiet:
            print(f"replay: playing {len(topics)} topic(s) of {bag.path} at rate {args.rate:g}", flush=True)
        t_start = time.monotonic()
        last_report = t_start
        for topic, _msgtype, log_ns, raw in bag.iter_raw(topics):
            if first_log is None:
                first_log = log_ns
            due = ((log_ns - first_log) * 1e-9 - args.start) / args.rate
            if due < 0:
                continue
            while True:
                wait = t_start + due - time.monotonic()
                if wait <= 0:
                    break
                time.sleep(min(wait, 0.1))
            try:
                pubs[topic].publish(raw)
            except Exception:  # noqa: BLE001 - rclpy's SIGINT handler may shut the context mid-publish
                if rclpy.ok():
                    raise
                raise _Stop from None  # interrupted: the same clean exit as KeyboardInterrupt
            n_pub += 1
            if not args.quiet and time.monotonic() - last_report > 2.0:
                last_report = time.monotonic()
                print(f"replay: {n_pub} messages, bag time {(log_ns - first_log) * 1e-9:.1f} s", flush=True)
        time.sleep(0.2)  # let the last messages leave
        if not args.quiet:
            print(f"replay: done, {n_pub} messages on {len(topics)} topics")
    except (KeyboardInterrupt, _Stop):
        if not args.quiet:
            print(f"replay: interrupted after {n_pub} messages")
    except BagError as exc:
        print(f"replay: error: {exc}", file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGTERM, old)
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
