"""Tests of the replay tool (file named test_regress_* because the brief limits this work to
test_analyze*/test_compare*/test_regress* files).

replay runs as a real process on a ROS_DOMAIN_ID held by the test (uvms_bringup.domain, localhost-only
discovery); an rclpy subscriber in the test receives what it publishes and compares with the values
written into the synthetic bag.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from synthetic_bag import write_synthetic_bag

from uvms_bringup import replay  # noqa: E402
from uvms_bringup.domain import exclusive_domain, isolated_env  # noqa: E402

SRC = str(Path(__file__).resolve().parents[1])


@pytest.fixture
def domain():
    """A ROS_DOMAIN_ID held exclusively for the test."""
    with exclusive_domain() as d:
        yield d


def _env(domain):
    env = isolated_env(domain)
    env["PYTHONPATH"] = SRC + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _in_domain(monkeypatch, domain):
    """This process's rclpy (the test's subscriber) in the same isolated domain."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("ROS_LOCALHOST_ONLY", raising=False)


def test_due_times_pure():
    d = replay.due_times_s([10**9, 2 * 10**9, 4 * 10**9], rate=2.0)
    assert d.tolist() == [0.0, 0.5, 1.5]
    d = replay.due_times_s([0, 10**9], rate=1.0, start_s=0.5)
    assert d.tolist() == [-0.5, 0.5]
    assert replay.parse_topics(["/a,/b", "/c"], {}) == ["/a", "/b", "/c"]
    assert replay.parse_topics(None, {"/clock": 1, "/uvms/wrench": 1, "/uvms/tau": 1}) == [
        "/clock",
        "/uvms/wrench",
    ]
    # a graph run under /robot2 with its private clock (run_graph --namespace robot2 --private-clock)
    private = {"/robot2/clock": 1, "/robot2/odom": 1, "/robot2/tau": 1}
    assert replay.parse_topics(None, private, "/robot2") == ["/robot2/clock", "/robot2/odom"]


def test_replay_publishes_recorded_values_with_scaled_timing(tmp_path, monkeypatch, domain):
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from uvms_msgs.msg import ContactState

    p = tmp_path / "bag"
    s = write_synthetic_bag(p)
    _in_domain(monkeypatch, domain)
    rclpy.init()
    node = rclpy.create_node("replay_test_sub")
    got = []
    node.create_subscription(  # (publication time by the replay's middleware, ns; f; stamp)
        ContactState,
        "/uvms/contact_true",
        lambda m, info: got.append(
            (info["source_timestamp"], m.f, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
        ),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
    )
    clocks = []
    node.create_subscription(
        Clock,
        "/clock",
        lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
    )
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "uvms_bringup.replay",
            str(p),
            "--rate",
            "2",
            "--topics",
            "/uvms/contact_true,/clock",
            "--wait",
            "15",
            "--quiet",
        ],
        env=_env(domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and (
            proc.poll() is None or len(got) < s["n"] or len(clocks) < s["n"]
        ):
            rclpy.spin_once(node, timeout_sec=0.05)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        rclpy.shutdown()
    assert proc.returncode == 0, err
    assert len(got) == s["n"], (len(got), err)
    assert [g[1] for g in got] == pytest.approx(list(s["f"]))
    assert [g[2] for g in got] == [int(x) for x in s["stamp"]]
    assert clocks == [int(x) for x in s["stamp"]]
    # bag log-time span of /uvms/contact_true is (wall[-1] - wall[0]); at rate 2 the replay publishes it in
    # half that time (its own publication times, as its middleware stamped them: the receiver's scheduling
    # under load does not enter; the replay's late wake-ups do, a few ms each)
    span_bag = (int(s["wall"][-1]) - int(s["wall"][0])) * 1e-9
    span_pub = (got[-1][0] - got[0][0]) * 1e-9
    assert span_pub == pytest.approx(span_bag / 2, rel=0.25), (span_pub, span_bag)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_replay_sigint_is_clean(tmp_path, sig, domain):
    p = tmp_path / "bag"
    write_synthetic_bag(p)
    proc = subprocess.Popen(
        [sys.executable, "-m", "uvms_bringup.replay", str(p), "--rate", "0.05", "--wait", "0"],
        env=_env(domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # signalled once playback has started (its first line), however long the start-up took
    first = proc.stdout.readline()
    assert first.startswith("replay: playing "), first + proc.stderr.read()
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert "replay: interrupted after" in out, out


def test_replay_errors(tmp_path, domain):
    env = _env(domain)
    r = subprocess.run(
        [sys.executable, "-m", "uvms_bringup.replay", str(tmp_path)], capture_output=True, text=True, env=env
    )
    assert r.returncode == 1 and "not a rosbag2 directory" in r.stderr and "Traceback" not in r.stderr
    p = tmp_path / "bag"
    write_synthetic_bag(p, skip_topics=("/uvms/odom",))
    r = subprocess.run(
        [sys.executable, "-m", "uvms_bringup.replay", str(p), "--topics", "/uvms/odom", "/nope"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 1 and "/uvms/odom" in r.stderr and "/nope" in r.stderr
    r = subprocess.run(
        [sys.executable, "-m", "uvms_bringup.replay", str(p), "--rate", "0"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 2
    r = subprocess.run(
        [sys.executable, "-m", "uvms_bringup.replay", "--help"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0 and "--rate" in r.stdout and "examples" in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "uvms_bringup.replay", str(p), "--ros-args", "-r", "no_separator"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 2 and "invalid ROS arguments" in r.stderr and "Traceback" not in r.stderr


def test_split_ros_args():
    own, ros = replay.split_ros_args(["b", "--rate", "2", "--ros-args", "-r", "__ns:=/x", "--", "--quiet"])
    assert own == ["b", "--rate", "2", "--quiet"]
    assert ros == ["replay", "b", "--rate", "2", "--ros-args", "-r", "__ns:=/x", "--", "--quiet"]
    assert replay.split_ros_args(["b"]) == (["b"], ["replay", "b"])


def test_replay_honours_ros_args(tmp_path, monkeypatch, domain):
    """--ros-args reach the replay node: its name and namespace are remapped, and so is a topic."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    p = tmp_path / "bag"
    s = write_synthetic_bag(p)
    _in_domain(monkeypatch, domain)
    rclpy.init()
    node = rclpy.create_node("replay_ros_args_test")
    got = []
    node.create_subscription(
        WrenchStamped,
        "/remapped/wrench",
        lambda m: got.append(m.wrench.force.x),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
    )
    cmd = [sys.executable, "-m", "uvms_bringup.replay", str(p), "--topics", "/uvms/wrench", "--wait", "15"]
    cmd += ["--ros-args", "-r", "__node:=replay_renamed", "-r", "__ns:=/ns1"]
    cmd += ["-r", "/uvms/wrench:=/remapped/wrench", "--", "--quiet"]
    proc = subprocess.Popen(cmd, env=_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = set()
    try:
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and (proc.poll() is None or len(got) < s["n"]):
            rclpy.spin_once(node, timeout_sec=0.05)
            seen.update(node.get_node_names_and_namespaces())
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        node.destroy_node()
        rclpy.shutdown()
    assert proc.returncode == 0, err
    assert ("replay_renamed", "/ns1") in seen, seen
    assert not any(name == "uvms_replay" for name, _ in seen), seen
    assert got == pytest.approx(list(s["f"])), (len(got), err)
    assert out == "", out  # --quiet after -- reached the tool's own arguments
