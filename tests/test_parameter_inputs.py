"""Bad ROS parameters end in ONE line and exit code 2, never a traceback: through -p NAME:=VALUE and
through --params-file FILE (a missing file, broken YAML, bytes that are not UTF-8, a file for another
node, a misspelt name, a bad value in the file), for empty lists, wrong types, out-of-range numbers,
wrong list lengths and values that are not one of the choices.

The nodes run in this process through their main functions (run_node: rclpy.init, the node's
declarations, then the failure before spinning); stdout and stderr are captured at the file-descriptor
level (capfd), so a line rcl itself would print counts too (the nodes' [INFO] start-up log lines
aside). Each node's list parameters accept or refuse an empty list as their declaration says
(Param.length / min_length).
"""

from __future__ import annotations

import importlib

import pytest
import yaml

from uvms_ros_common.parameter_schema import Param, ParameterValueError

NODES = {
    "simulator": "uvms_sim.simulator_node",
    "kinematic_cbf": "uvms_cbf_control.kinematic_cbf_node",
    "dynamic_cbf": "uvms_cbf_control.dynamic_cbf_node",
    "recorder": "uvms_bringup.recorder_node",
    "scene_publisher": "uvms_viz.scene_publisher_node",
    "foxglove_bridge": "uvms_bringup.foxglove_bridge",
}


@pytest.fixture
def run(monkeypatch, ros_domain, capfd, tmp_path):
    """run(node, *ros_args) -> (exit code, the stderr lines) of the node's main in this process."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain))
    monkeypatch.setenv("UVMS_REPO_ROOT", str(tmp_path))  # the recorder's bags (never reached here)

    def go(node, *ros_args):
        capfd.readouterr()
        code = importlib.import_module(NODES[node]).main([node, "--ros-args", *ros_args])
        out, err = capfd.readouterr()
        assert "Traceback" not in out + err, err
        # the node's own start-up log ([INFO] ..., e.g. the simulator's scenario line before a file check
        # that needs the built node) is not error output; every other line counts
        return code, [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("[INFO] ")]

    return go


def one_line(code, lines, *words):
    assert code == 2, lines
    assert len(lines) == 1, lines
    assert lines[0].startswith("error: "), lines
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------------------------------- -p NAME:=VALUE
@pytest.mark.parametrize(
    "node, args, words",
    [
        ("simulator", ["sensor_bias:=[]"], ["'sensor_bias' must have 6 entries, got 0"]),
        ("simulator", ["sensor_bias:=[1.0, 2.0]"], ["'sensor_bias' must have 6 entries, got 2"]),
        ("simulator", ["sensor_bias:=[1.0, 2.0, 3.0, 4.0, 5.0, .nan]"], ["'sensor_bias' entry 5", "finite"]),
        ("simulator", ["sensor_bias:=['a', 'b']"], ["'sensor_bias' entry 0 must be a number"]),
        ("simulator", ["tau_timeout:=fast"], ["'tau_timeout' must be a number (double), got string 'fast'"]),
        ("simulator", ["tau_timeout:=[]"], ["'tau_timeout' must be a number (double), got no value"]),
        ("simulator", ["clock_rate_hz:=0.5"], ["'clock_rate_hz' = 0.5 outside [1.0, 10000.0]"]),
        ("simulator", ["noise_ratio:=.nan"], ["'noise_ratio' must be a finite number, got nan"]),
        ("simulator", ["seed:=1.5"], ["'seed' must be an integer, got double 1.5"]),
        ("simulator", ["seed:=-7"], ["'seed' = -7 outside [-1, 2147483647]"]),
        ("simulator", ["lockstep:=maybe"], ["'lockstep' must be true or false, got string 'maybe'"]),
        ("simulator", ["wait_for_nodes:=[1, 2]"], ["'wait_for_nodes' entry 0 must be a string"]),
        ("simulator", ["wait_for_nodes:=nobody"], ["'wait_for_nodes' must be a list (string[])"]),
        ("simulator", ["scenario:=5"], ["'scenario' must be a string, got integer 5"]),
        ("simulator", ["scenario:=no_such_scenario"], ["scenario 'no_such_scenario'", "not found"]),
        ("kinematic_cbf", ["sensor_qos:=fast"], ["'sensor_qos' = 'fast': expected one of auto, reliable"]),
        ("dynamic_cbf", ["sensor_qos:=reliabel"], ["expected one of", "(did you mean 'reliable'?)"]),
        ("kinematic_cbf", ["stale_timeout:=0"], ["'stale_timeout' = 0.0 outside [0.001, 10.0]"]),
        ("dynamic_cbf", ["kinematic_cbf:=2"], ["'kinematic_cbf' must be true or false, got integer 2"]),
        ("recorder", ["queue_depth:=0"], ["'queue_depth' = 0 outside [1, 100000]"]),
        ("recorder", ["topics:=[3]"], ["'topics' entry 0 must be a string"]),
        ("foxglove_bridge", ["port:=70000"], ["'port' = 70000 outside [0, 65535]"]),
        ("foxglove_bridge", ["discover:=[]"], ["'discover' must be true or false, got no value"]),
        ("scene_publisher", ["force_scale:=abc"], ["'force_scale' must be a number (double)"]),
    ],
)
def test_a_bad_value_is_one_line_naming_the_parameter(run, node, args, words):
    code, lines = run(node, *[a for arg in args for a in ("-p", arg)])
    one_line(code, lines, *words)


def test_an_empty_list_is_accepted_where_the_declaration_says_so(run):
    # wait_for_nodes may be empty (sim time starts without waiting for a node): the node goes on to its
    # next parameter, whose bad value is then the one line (it was a TypeError traceback at start-up)
    code, lines = run("simulator", "-p", "wait_for_nodes:=[]", "-p", "start_timeout:=-1.0")
    one_line(code, lines, "'start_timeout' = -1.0 outside [0.0, 3600.0]")
    code, lines = run("foxglove_bridge", "-p", "topics:=[]", "-p", "queue_depth:=0")
    one_line(code, lines, "'queue_depth' = 0 outside [1, 10000]")


def test_an_integer_list_for_a_double_list_is_accepted(run):
    code, lines = run("simulator", "-p", "sensor_bias:=[1, 2, 3, 4, 5, 6]", "-p", "seed:=-7")
    one_line(code, lines, "'seed' = -7 outside")


# --------------------------------------------------------------------------------- --params-file FILE
def write(tmp_path, content, name="params.yaml"):
    p = tmp_path / name
    p.write_bytes(content if isinstance(content, bytes) else yaml.safe_dump(content).encode())
    return p


def test_a_missing_or_unreadable_parameters_file(run, tmp_path):
    missing = tmp_path / "nope.yaml"
    code, lines = run("simulator", "--params-file", str(missing))
    one_line(code, lines, f"--params-file {missing}: cannot read (No such file or directory)")
    code, lines = run("simulator", "--params-file", str(tmp_path))
    one_line(code, lines, f"--params-file {tmp_path}: cannot read")


def test_broken_yaml_names_its_line(run, tmp_path):
    p = write(tmp_path, b"/**:\n  ros__parameters:\n    seed: [1\n")
    code, lines = run("simulator", "--params-file", str(p))
    one_line(code, lines, f"--params-file {p}:", "YAML syntax error")
    p = write(tmp_path, b"/**:\n  ros__parameters:\n    scenario: pap\xffer\n")
    code, lines = run("simulator", "--params-file", str(p))
    one_line(code, lines, f"--params-file {p}:3: not UTF-8 text (byte 0xff")


def test_a_file_that_is_not_a_parameters_file(run, tmp_path):
    p = write(tmp_path, {"seed": 3})
    code, lines = run("simulator", "--params-file", str(p))
    one_line(code, lines, f"--params-file {p}:1: section 'seed' must be {{ros__parameters:")
    p = write(tmp_path, b"[1, 2]\n")
    code, lines = run("simulator", "--params-file", str(p))
    one_line(code, lines, f"--params-file {p}: expected a mapping 'NODE_NAME: {{ros__parameters:")


def test_a_file_for_another_node(run, tmp_path):
    p = write(tmp_path, {"/uvms/kinematic_cbf": {"ros__parameters": {"stale_timeout": 0.2}}})
    code, lines = run("simulator", "--params-file", str(p))
    one_line(code, lines, "no section for node /uvms/simulator (the file has /uvms/kinematic_cbf;")


def test_a_misspelt_name_in_the_nodes_own_section(run, tmp_path):
    p = write(tmp_path, {"/uvms/kinematic_cbf": {"ros__parameters": {"stale_timout": 0.2}}})
    code, lines = run("kinematic_cbf", "--params-file", str(p))
    one_line(
        code, lines, "/uvms/kinematic_cbf has no parameter 'stale_timout' (did you mean 'stale_timeout'?)"
    )


@pytest.mark.parametrize(
    "node, params, words",
    [
        ("simulator", {"tau_timeout": "fast"}, ["'tau_timeout' must be a number (double)"]),
        ("simulator", {"sensor_bias": [0.0, 1.0]}, ["'sensor_bias' must have 6 entries, got 2"]),
        ("simulator", {"duration": -1.0}, ["'duration' = -1.0 outside [0.0, 1000000.0]"]),
        ("kinematic_cbf", {"sensor_qos": "fast"}, ["'sensor_qos' = 'fast': expected one of"]),
    ],
)
def test_a_bad_value_in_a_parameters_file(run, tmp_path, node, params, words):
    p = write(tmp_path, {"/**": {"ros__parameters": params}})
    code, lines = run(node, "--params-file", str(p))
    one_line(code, lines, *words)


def test_a_list_of_mixed_types_which_rcl_refuses_is_one_line(run, tmp_path):
    p = write(tmp_path, b"/**:\n  ros__parameters:\n    wait_for_nodes: [a, 1.5]\n")
    code, lines = run("simulator", "--params-file", str(p))
    one_line(code, lines, f"--params-file {p}:3: parameter 'wait_for_nodes': a list holds values of one type")


def test_ros_arguments_rcl_refuses_end_in_one_error_line(run):
    """Arguments only rcl parses (a remap rule): rcl logs its own '[ERROR] [rcl]: Failed to parse global
    arguments' line before it raises (C logging, not ours to silence); ours follows, and the exit is 2
    (it was a RCLError traceback and exit 1)."""
    code, lines = run("simulator", "-r", "not a remap")
    assert code == 2 and len(lines) == 2 and lines[0].endswith("[rcl]: Failed to parse global arguments")
    assert lines[1].startswith("error: invalid ROS arguments (failed to initialize rcl: Couldn't parse remap")


# -------------------------------------------------------------------------------------------- pure parts
def every_param():
    for module in NODES.values():
        yield from importlib.import_module(module).PARAMETERS


@pytest.mark.parametrize("param", [p for p in every_param() if p.is_list], ids=lambda p: p.name)
def test_every_list_parameter_accepts_or_refuses_an_empty_list_in_one_line(param):
    if param.length or param.min_length:
        with pytest.raises(ParameterValueError) as info:
            param.check(None)  # what rclpy gives for -p NAME:=[]
        assert "\n" not in str(info.value) and repr(param.name) in str(info.value)
    else:
        assert param.check(None) == [] and param.check([]) == []


def test_the_check_coerces_and_refuses():
    p = Param("rate", 1.0, "a rate", low=0.5, high=2.0)
    assert p.check(1) == 1.0 and isinstance(p.check(1), float)
    for bad in (True, "1", None, float("inf"), 3.0):
        with pytest.raises(ParameterValueError, match="'rate'"):
            p.check(bad)
    c = Param("mode", "a", "a mode", choices=("a", "b"))
    assert c.check("b") == "b" and "one of a, b" in c.descriptor().additional_constraints
    v = Param("v", [0.0, 0.0], "a vector", length=2)
    assert v.check([1, 2]) == [1.0, 2.0] and v.descriptor().additional_constraints == "2 entries"
