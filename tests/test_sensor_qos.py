"""Sensor QoS: a controller's sensor subscriptions (odometry, joint states, wrench) are best effort in
a live graph (sensor_qos auto without compute_on_inputs), so a best-effort wrench publisher (a sensor
driver's usual QoS) connects and the controller computes from its samples; with sensor_qos:=reliable
the same publisher does not match and the controller never gets a wrench (what the check would see if
the default were reliable). Lockstep keeps reliable inputs (auto with compute_on_inputs; unit test in
uvms_ros_common/test)."""

import json
import signal
import subprocess
import sys

from testenv import REPO_ROOT

from uvms_bringup.run_graph import executable

PUBLISHER = REPO_ROOT / "tests" / "helpers" / "sensor_publisher.py"
SECONDS = 6.0


def run_against_kinematic(env, tmp_path, *ros_args):
    """Start kinematic_cbf (wall clock, its own timer) with ros_args, feed it for SECONDS; the feeder's
    JSON report."""
    log = open(tmp_path / "kinematic_cbf.log", "w")
    node = subprocess.Popen(
        [
            executable("uvms_cbf_control", "kinematic_cbf"),
            "--ros-args",
            "-p",
            "stale_timeout:=1.0",
            *ros_args,
        ],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        r = subprocess.run(
            [sys.executable, str(PUBLISHER), str(SECONDS)],
            env=env,
            capture_output=True,
            text=True,
            timeout=120,
        )
    finally:
        node.send_signal(signal.SIGINT)
        code = node.wait(30)
    assert r.returncode == 0 and code == 0, r.stderr + (tmp_path / "kinematic_cbf.log").read_text()
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_a_best_effort_wrench_publisher_feeds_the_controller_by_default(tmp_path, ros_env):
    out = run_against_kinematic(ros_env, tmp_path)
    assert out["wrench_subscriptions"] == 1, out
    assert out["matched"] >= 20 and out["matched"] == out["statuses"], out  # computed from our wrench


def test_with_reliable_sensor_qos_the_best_effort_publisher_does_not_connect(tmp_path, ros_env):
    out = run_against_kinematic(ros_env, tmp_path, "-p", "sensor_qos:=reliable")
    assert out["wrench_subscriptions"] == 0 and out["statuses"] == 0, out
    assert "waiting for wrench" in (tmp_path / "kinematic_cbf.log").read_text()
