"""Benchmark of plain rclpy messaging between two processes (a script, not a test): the floor under the
graph's e2e latency on this machine, measured in the same run.

    tools/with_env python bench/bench_pingpong.py [--count N]

Two processes (this script with --role ping / --role pong) in a ROS_DOMAIN_ID held for the run
(uvms_bringup.domain, localhost-only discovery). Nothing of the project but the message type: plain
rclpy nodes, rclpy.spin_once, the default executor. ping publishes a geometry_msgs/WrenchStamped (the
simulator's wrench type, RELIABLE) at 100 Hz, its header stamp = time.time_ns() just before publish(),
its sequence number in wrench.torque.x; pong publishes the same message back from its subscription
callback, after writing into it (torque.z) its own receive time minus the stamp. ping sends WARMUP + COUNT
messages (once both directions are matched) and keeps the replies to the last COUNT.

Keys (flat, into bench/results.json through run_all.py):
  pingpong_ms_p50 / _p99           one-way latency = round trip / 2 (ping's clock only)
  pingpong_forward_ms_p50 / _p99   ping -> pong alone: pong's receive time - the stamp (one machine, one
                                   clock), beside it as a check of the halving
  pingpong_count, pingpong_lost    replies kept; messages sent after the warm-up that got no reply
Both processes end by themselves after their time limit; run() stops pong with SIGINT (kill after 5 s).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time

COUNT, WARMUP, RATE_HZ = 2000, 200, 100.0
PING_TOPIC, PONG_TOPIC = "/bench/ping", "/bench/pong"
DISCOVERY_TIMEOUT_S = 30.0
TAIL_S = 1.0  # ping waits this long after its last message for the last replies


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def role(name, count, limit_s) -> int:
    """One side of the ping-pong, in this process. ping prints {"rtt_ns": [...], "fwd_ns": [...],
    "sent": N} (the replies after the warm-up) on stdout."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    deadline = time.monotonic() + limit_s
    rclpy.init()
    node = rclpy.create_node(f"bench_{name}")
    try:
        if name == "pong":
            pub = node.create_publisher(WrenchStamped, PONG_TOPIC, qos)

            def echo(msg):
                msg.wrench.torque.z = float(time.time_ns() - stamp_ns(msg))  # forward latency, ns
                pub.publish(msg)

            node.create_subscription(WrenchStamped, PING_TOPIC, echo, qos)
            while time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.1)
            return 0
        replies = []

        def on_reply(msg):
            if msg.wrench.torque.x >= WARMUP:  # the message's sequence number
                replies.append((time.time_ns() - stamp_ns(msg), msg.wrench.torque.z))

        pub = node.create_publisher(WrenchStamped, PING_TOPIC, qos)
        sub = node.create_subscription(WrenchStamped, PONG_TOPIC, on_reply, qos)
        found = time.monotonic() + DISCOVERY_TIMEOUT_S
        while pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0:
            rclpy.spin_once(node, timeout_sec=0.05)
            if time.monotonic() > found:
                print(f"bench_pingpong: no pong within {DISCOVERY_TIMEOUT_S:g} s", file=sys.stderr)
                return 1
        msg = WrenchStamped()
        msg.header.frame_id = "ft_sensor"
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z = 1.0, 2.0, 3.0
        total, sent = WARMUP + count, 0
        next_t = time.monotonic()
        while sent < total and time.monotonic() < deadline:
            now = time.monotonic()
            if now >= next_t:
                t = time.time_ns()
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
                msg.wrench.torque.x = float(sent)
                pub.publish(msg)
                sent += 1
                next_t += 1.0 / RATE_HZ
            rclpy.spin_once(node, timeout_sec=max(0.0, next_t - time.monotonic()))
        end = time.monotonic() + TAIL_S
        while time.monotonic() < min(end, deadline) and len(replies) < count:
            rclpy.spin_once(node, timeout_sec=0.05)
        out = {"rtt_ns": [r for r, _ in replies], "fwd_ns": [f for _, f in replies], "sent": sent - WARMUP}
        print(json.dumps(out), flush=True)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def stop(proc) -> str:
    """SIGINT, kill after 5 s; the process's stderr."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err or ""


def run(verbose: bool = True, count: int = COUNT) -> dict:
    import numpy as np

    from uvms_bringup.domain import exclusive_domain, isolated_env

    limit_s = (WARMUP + count) / RATE_HZ + DISCOVERY_TIMEOUT_S + 30.0
    me = os.path.abspath(__file__)
    with exclusive_domain() as domain:
        env = isolated_env(domain)

        def start(name):
            cmd = [sys.executable, me, "--role", name, "--count", str(count), "--limit-s", str(limit_s)]
            out = subprocess.PIPE if name == "ping" else subprocess.DEVNULL
            return subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.PIPE, text=True)

        pong = start("pong")
        ping = None
        try:
            ping = start("ping")
            out, err = ping.communicate(timeout=limit_s + 10.0)
        finally:
            if ping is not None and ping.poll() is None:
                stop(ping)
            pong_err = stop(pong)
    if ping.returncode != 0 or not out.strip():
        raise RuntimeError(f"ping exited {ping.returncode}:\n{err[-2000:]}{pong_err[-2000:]}")
    data = json.loads(out.strip().splitlines()[-1])
    rtt = np.asarray(data["rtt_ns"], dtype=float) * 1e-6
    fwd = np.asarray(data["fwd_ns"], dtype=float) * 1e-6
    if rtt.size == 0:
        raise RuntimeError("no reply after the warm-up")
    res = dict(
        pingpong_ms_p50=float(np.percentile(rtt / 2, 50)),
        pingpong_ms_p99=float(np.percentile(rtt / 2, 99)),
        pingpong_forward_ms_p50=float(np.percentile(fwd, 50)),
        pingpong_forward_ms_p99=float(np.percentile(fwd, 99)),
        pingpong_count=float(rtt.size),
        pingpong_lost=float(data["sent"] - rtt.size),
    )
    if verbose:
        print(
            f"rclpy ping-pong, WrenchStamped at {RATE_HZ:g} Hz, {rtt.size} replies after {WARMUP} warm-up "
            f"({res['pingpong_lost']:g} lost): one-way (round trip / 2) p50 {res['pingpong_ms_p50']:.3f} ms, "
            f"p99 {res['pingpong_ms_p99']:.3f} ms; forward alone p50 "
            f"{res['pingpong_forward_ms_p50']:.3f} ms, p99 {res['pingpong_forward_ms_p99']:.3f} ms"
        )
    return res


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--count", type=int, default=COUNT, help=f"replies kept after the warm-up ({COUNT})")
    p.add_argument("--role", choices=("ping", "pong"), help=argparse.SUPPRESS)
    p.add_argument("--limit-s", type=float, default=300.0, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.role:
        return role(args.role, args.count, args.limit_s)
    run(count=args.count)
    return 0


if __name__ == "__main__":
    sys.exit(main())
