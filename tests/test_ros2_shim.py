"""The venv's `ros2` stand-in (tools/ros2_shim.py, installed by `make venv` as .venv/bin/ros2): the
verbs the README uses, in ros2cli's output formats, against a small running publisher; everything else
refused in one line with exit code 2."""

import importlib.util
import os
import re
import signal
import subprocess
import sys

import pytest
from testenv import REPO_ROOT

ROS2 = REPO_ROOT / ".venv" / "bin" / "ros2"
SHIM = REPO_ROOT / "tools" / "ros2_shim.py"
TOPIC = "/shim_test/chatter"
HZ_LINE = re.compile(
    r"^average rate: (\d+\.\d{3})\n\tmin: \d+\.\d{3}s max: \d+\.\d{3}s std dev: \d+\.\d{5}s window: \d+$",
    re.M,
)

PUBLISHER = f"""
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("shim_test_publisher")
pub = node.create_publisher(String, "{TOPIC}", 10)
count = [0]
def tick():
    count[0] += 1
    pub.publish(String(data=f"hello {{count[0]}}"))
node.create_timer(0.05, tick)
try:
    rclpy.spin(node)
except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
    pass
"""


def load_shim():
    spec = importlib.util.spec_from_file_location("ros2_shim", SHIM)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def ros2(*args, env=None, timeout=60):
    return subprocess.run([str(ROS2), *args], env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def publisher(ros_env):
    proc = subprocess.Popen([sys.executable, "-c", PUBLISHER], env=ros_env)
    yield ros_env
    proc.send_signal(signal.SIGINT)
    proc.wait(10)


def test_make_venv_installed_it_in_the_venv_only():
    assert ROS2.is_file() and str(SHIM) in ROS2.read_text()
    assert not (REPO_ROOT / "tools" / "ros2").exists()  # tools/ is never on a full install's PATH either


def test_help_and_unknown_commands():
    r = ros2("--help")
    assert r.returncode == 0 and r.stdout.startswith("usage: ros2 COMMAND") and "exit codes" in r.stdout
    for argv in (
        ["bag", "record", "-a"],
        ["topic", "pub", "/x"],
        ["launch", "uvms_bringup", "x.py"],
        ["pkg"],
    ):
        r = ros2(*argv)
        assert r.returncode == 2, (argv, r.stdout, r.stderr)
        assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
        assert "not supported" in r.stderr and "ros2cli" in r.stderr, r.stderr


def test_pkg_executables_lists_pkg_exe_lines():
    r = ros2("pkg", "executables")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert all(len(line.split(" ")) == 2 for line in lines), lines
    assert {
        "uvms_bringup run_graph",
        "uvms_bringup foxglove_bridge",
        "uvms_sim simulator",
        "uvms_analysis analyze",
        "uvms_headless headless",
        "uvms_campaign campaign",
    } <= set(lines)
    r = ros2("pkg", "executables", "uvms_analysis")
    assert r.stdout.splitlines() == [
        "uvms_analysis analyze",
        "uvms_analysis compare",
        "uvms_analysis regress",
    ]
    r = ros2("pkg", "executables", "uvms_cbf_control")
    assert r.stdout.splitlines() == ["uvms_cbf_control dynamic_cbf", "uvms_cbf_control kinematic_cbf"]
    r = ros2("pkg", "executables", "no_such_package")
    assert r.returncode == 1 and r.stderr == "ros2: Package 'no_such_package' not found\n"


def test_run_starts_what_ros2_run_starts():
    r = ros2("run", "uvms_headless", "check_scenario", "--help")
    assert r.returncode == 0 and "exit codes" in r.stdout.lower()
    r = ros2("run", "uvms_bringup", "no_such_exe")
    assert r.returncode == 1 and "No executable found" in r.stderr


def test_topic_list_echo_and_hz_against_a_publisher(publisher):
    env = publisher
    # A fresh participant sees its peers after 0.05-3 s (Fast DDS's announcements; ros2cli hides that
    # behind its daemon): `topic list` waits until the graph has settled, so every call of a running
    # graph lists its topics, without a retry (the publisher is up: its first echo came).
    assert ros2("topic", "echo", TOPIC, "--once", env=env).returncode == 0
    for argv, line in ((["-t"], f"{TOPIC} [std_msgs/msg/String]"), ([], TOPIC)) * 2:
        r = ros2("topic", "list", *argv, env=env)
        assert r.returncode == 0 and all(t.startswith("/") for t in r.stdout.splitlines()), r.stderr
        assert line in r.stdout.splitlines(), r.stdout + r.stderr

    r = ros2("topic", "echo", TOPIC, "--once", env=env)
    assert r.returncode == 0, r.stderr
    assert re.fullmatch(r"data: hello \d+\n---\n", r.stdout), r.stdout

    hz = subprocess.Popen(
        [str(ROS2), "topic", "hz", TOPIC], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    # stopped after its third report (each is two lines), however long its start-up and discovery took
    lines = [hz.stdout.readline() for _ in range(6)]
    hz.send_signal(signal.SIGINT)
    out, err = hz.communicate(timeout=30)
    out = "".join(lines) + out
    assert hz.returncode == 0, err
    rates = [float(m) for m in HZ_LINE.findall(out)]
    assert len(rates) >= 3, out + err
    assert 10.0 < rates[-1] < 30.0, out  # published at 20 Hz


def test_formats_are_ros2clis():
    shim = load_shim()
    report = shim.hz_report([0.0, 0.1, 0.2, 0.3])
    assert report == "average rate: 10.000\n\tmin: 0.100s max: 0.100s std dev: 0.00000s window: 3"
    assert shim.hz_report([1.0]) is None
    from geometry_msgs.msg import WrenchStamped

    msg = WrenchStamped()
    msg.header.frame_id = "ft_sensor"
    msg.wrench.force.z = 1.5
    text = shim.message_to_yaml(msg)
    assert text.startswith("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: ft_sensor\nwrench:\n")
    assert "  force:\n    x: 0.0\n    y: 0.0\n    z: 1.5\n" in text
    from sensor_msgs.msg import JointState

    text = shim.message_to_yaml(JointState(name=["joint_1"], position=[0.5]))
    assert "name:\n- joint_1\nposition:\n- 0.5\nvelocity: []\n" in text
    with pytest.raises(shim.Usage, match="supported: -t"):
        shim.parse(["topic", "list", "--verbose"])
    assert shim.parse(["topic", "echo", "uvms/odom"])[1]["topic"] == "/uvms/odom"


def test_a_real_ros2_on_path_takes_over(tmp_path):
    """A full install's ros2cli on PATH (here a fake one) gets every command: nothing is shadowed."""
    fake = tmp_path / "ros2"
    fake.write_text('#!/bin/sh\necho "real ros2cli: $*"\n')
    fake.chmod(0o755)
    env = dict(os.environ, PATH=f"{ROS2.parent}{os.pathsep}{tmp_path}{os.pathsep}{os.environ['PATH']}")
    r = ros2("bag", "record", "-a", env=env)
    assert r.returncode == 0 and r.stdout == "real ros2cli: bag record -a\n", r.stdout + r.stderr
    shim = load_shim()
    assert shim.real_ros2(path=str(ROS2.parent), own_dir=str(ROS2.parent)) is None
