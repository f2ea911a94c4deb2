"""Parameters as ROS users expect: the standard parameter services answer list/get/describe from
another process (what `ros2 param` does), `--ros-args --params-file FILE` sets a node's parameters (the
node reports the file's value through the services and on /diagnostics), and `parameter_services:=false`
(run_graph --no-parameter-services) starts a node without them."""

import json
import subprocess
import sys

import yaml
from testenv import REPO_ROOT

from uvms_bringup.run_graph import executable

CLIENT = REPO_ROOT / "tests" / "helpers" / "param_client.py"
NAMES = ["stale_timeout", "sensor_qos", "scenario", "parameter_services"]


def start_kinematic(env, tmp_path, *ros_args):
    log = open(tmp_path / "kinematic_cbf.log", "w")
    return subprocess.Popen(
        [executable("uvms_cbf_control", "kinematic_cbf"), "--ros-args", *ros_args],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )


def ask(env, *args):
    r = subprocess.run(
        [sys.executable, str(CLIENT), *args], env=env, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


def stop(proc):
    proc.send_signal(subprocess.signal.SIGINT)
    return proc.wait(30)


def test_params_file_sets_the_node_and_the_parameter_services_answer_from_another_process(tmp_path, ros_env):
    params = tmp_path / "kinematic.yaml"
    params.write_text(
        yaml.safe_dump(
            {"/uvms/kinematic_cbf": {"ros__parameters": {"stale_timeout": 0.25, "sensor_qos": "reliable"}}}
        )
    )
    node = start_kinematic(ros_env, tmp_path, "--params-file", str(params))
    try:
        out = ask(ros_env, "/uvms/kinematic_cbf", *NAMES)
    finally:
        code = stop(node)
    assert code == 0, (tmp_path / "kinematic_cbf.log").read_text()
    assert out["services"], "no parameter services"
    assert set(NAMES) | {"use_sim_time", "compute_on_inputs", "kinematic_cbf"} <= set(out["list"])
    assert out["get"] == {
        "stale_timeout": 0.25,  # from the file (default 0.1)
        "sensor_qos": "reliable",  # from the file (default auto)
        "scenario": "paper",
        "parameter_services": True,
    }
    described = out["describe"]["stale_timeout"]
    assert described["read_only"] and described["range"] == [[0.001, 10.0]]
    assert "stale" in described["description"]
    assert out["describe"]["sensor_qos"]["read_only"]
    # the node's own report uses the file's value
    assert float(out["diagnostics"]["stale_timeout_s"]) == 0.25


def test_parameter_services_can_be_switched_off(tmp_path, ros_env):
    node = start_kinematic(ros_env, tmp_path, "-p", "parameter_services:=false")
    try:
        out = ask(ros_env, "--wait=5", "/uvms/kinematic_cbf", "stale_timeout")
    finally:
        code = stop(node)
    assert code == 0
    assert out["services"] is False
    assert float(out["diagnostics"]["stale_timeout_s"]) == 0.1  # the node runs (and reports) all the same
