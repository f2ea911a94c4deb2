"""Command-line conventions of the project's tools: every executable of the workspace documents its
exit codes in --help; tools/ros2run --help succeeds; run_graph refuses a busy --domain-id in one line; one
syntax per kind of setting (KEY=VALUE for scenario keys and switches, NAME:=VALUE for ROS parameters).
"""

import re
import subprocess
import sys

import pytest
import yaml
from testenv import REPO_ROOT

from uvms_bringup import run_graph
from uvms_bringup.domain import exclusive_domain
from uvms_scenario.scenario import load_scenario, thaw

# (package, executable) of every console script of the workspace
EXECUTABLES = [
    (setup.parent.name, exe)
    for setup in sorted((REPO_ROOT / "ros2_ws" / "src").glob("*/setup.py"))
    for exe in re.findall(r'"(\w+) = uvms_\w+\.\w+:main"', setup.read_text())
]


def test_the_executable_list_is_read():
    names = {exe for _, exe in EXECUTABLES}
    assert {"run_graph", "recorder", "analyze", "replay", "campaign", "simulator", "dynamic_cbf"} <= names


@pytest.mark.parametrize("package,exe", EXECUTABLES)
def test_every_executable_documents_its_exit_codes(package, exe, ros_env):
    r = subprocess.run(
        [run_graph.executable(package, exe), "--help"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    text = r.stdout[r.stdout.lower().index("exit codes") :] if "exit codes" in r.stdout.lower() else ""
    assert text, f"{exe} --help does not list its exit codes"
    assert re.search(r"\b0\b", text) and re.search(r"\b2\b", text), text


def test_ros2run_help_prints_usage_and_exits_0():
    r = subprocess.run([str(REPO_ROOT / "tools" / "ros2run"), "--help"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: tools/ros2run PACKAGE EXECUTABLE")
    assert "  uvms_bringup run_graph" in r.stdout and "exit codes" in r.stdout
    r = subprocess.run([str(REPO_ROOT / "tools" / "ros2run")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.startswith("usage:")


def test_venv_ros2_help_documents_its_exit_codes():
    """The venv's ros2 stand-in (tools/ros2_shim.py; tests/test_ros2_shim.py tests its verbs)."""
    r = subprocess.run([str(REPO_ROOT / ".venv" / "bin" / "ros2"), "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.startswith("usage: ros2 COMMAND"), r.stderr
    text = r.stdout[r.stdout.index("exit codes") :]
    assert re.search(r"\b0\b", text) and re.search(r"\b2\b", text), text


def test_run_graph_refuses_a_busy_domain_in_one_line(tmp_path):
    with exclusive_domain() as domain:  # held by this test: busy for run_graph
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "uvms_bringup.run_graph",
                "--domain-id",
                str(domain),
                "--output-dir",
                str(tmp_path),
                "--duration",
                "1",
                "--quiet",
            ],
            capture_output=True,
            text=True,
            timeout=120,
        )
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and f"ROS_DOMAIN_ID {domain} is held by another run" in r.stderr
    assert not any(tmp_path.iterdir())


# ------------------------------------------------------------------------ one syntax per kind of setting


def _usage_error(argv):
    with pytest.raises(run_graph.UsageError) as info:
        run_graph.parse_args(argv)
    return str(info.value)


def test_run_graph_ros_parameters_take_name_colon_equals_value():
    args = run_graph.parse_args(
        [
            "--ctrl-param",
            "stale_timeout:=0.2",
            "--sim-param",
            "noise_ratio:=0.1",
            "--switch",
            "energy_cbf=false",
        ]
    )
    ros_args = run_graph.node_arguments(args, "/s.yaml", "paper", 5.0, "/out", "bag")
    for controller in ("kinematic_cbf", "dynamic_cbf"):
        pairs = list(zip(ros_args[controller][::2], ros_args[controller][1::2], strict=True))
        assert ("-p", "stale_timeout:=0.2") in pairs and ("-p", "energy_cbf:=false") in pairs
        assert ("-p", "scenario:=/s.yaml") in pairs
    assert "noise_ratio:=0.1" in ros_args["simulator"] and "stale_timeout:=0.2" not in ros_args["simulator"]
    assert "scenario_file:=/s.yaml" in ros_args["recorder"]
    for option in ("--sim-param", "--ctrl-param"):
        assert "expected NAME:=VALUE" in _usage_error([option, "noise_ratio=0.1"])
        assert "expected NAME:=VALUE" in _usage_error([option, ":=1"])


def test_run_graph_switches_and_scenario_keys_take_key_equals_value():
    assert "use --switch kinematic_cbf=false" in _usage_error(["--set", "kinematic_cbf=false"])
    assert "unknown switch" in _usage_error(["--switch", "stale_timeout=0.2"])
    assert "expected velocity_cbf=true or velocity_cbf=false" in _usage_error(["--switch", "velocity_cbf=0"])
    assert "NAME:=VALUE is for ROS parameters" in _usage_error(["--switch", "velocity_cbf:=false"])
    assert "NAME:=VALUE is for ROS parameters" in _usage_error(["--set", "contact.k:=330"])
    assert "dynamic.actuator_limits" in _usage_error(["--switch", "actuator_limits=false"])
    args = run_graph.parse_args(["--scenario", "paper", "--set", "contact.k=330", "--set", "seed=7"])
    scenario = run_graph.scenario_as_run(args)
    assert scenario.contact.k == 330.0 and scenario.seed == 7
    bad = run_graph.parse_args(["--scenario", "paper", "--set", "contact.k=-1"])
    with pytest.raises(run_graph.UsageError, match="contact.k"):
        run_graph.scenario_as_run(bad)


def test_run_graph_writes_the_scenario_as_run(tmp_path):
    args = run_graph.parse_args(["--scenario", "paper", "--set", "contact.k=330"])
    scenario = run_graph.scenario_as_run(args)
    path = run_graph.write_scenario(scenario, tmp_path, "--scenario paper --set contact.k=330")
    again = load_scenario(path)
    assert again.contact.k == 330.0 and thaw(again.source) == thaw(scenario.source)
    assert yaml.safe_load(open(path))["name"] == "paper"


def test_run_graph_main_prints_one_line_for_a_bad_option(capsys):
    assert run_graph.main(["--sim-param", "noise_ratio=0.1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("run_graph: error: --sim-param")


def test_help_texts_state_the_two_syntaxes(capsys):
    from uvms_campaign import cli as campaign_cli
    from uvms_headless import cli as headless_cli

    rg = run_graph.build_parser().format_help()
    for option, metavar in (
        ("--set", "KEY=VALUE"),
        ("--switch", "NAME=true|false"),
        ("--sim-param", "NAME:=VALUE"),
        ("--ctrl-param", "NAME:=VALUE"),
    ):
        assert f"{option} {metavar}" in rg, option
    assert "--set KEY=VALUE" in headless_cli.build_parser().format_help()
    assert "--switch NAME=true|false" in headless_cli.build_parser().format_help()
    with pytest.raises(SystemExit):
        campaign_cli.build_parser().parse_args(["run", "--help"])
    assert "--set KEY=VALUE" in capsys.readouterr().out


def test_run_graph_set_reaches_the_graph_and_the_bag(tmp_path):
    """A short lockstep run with --set: every node starts on the scenario as run, and the bag's
    scenario.yaml holds the override."""
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "uvms_bringup.run_graph",
            "--scenario",
            "paper",
            "--set",
            "contact.k=330",
            "--duration",
            "0.5",
            "--lockstep",
            "--output-dir",
            str(tmp_path),
            "--bag-name",
            "bag",
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    recorded = yaml.safe_load((tmp_path / "bag" / "scenario.yaml").read_text())
    assert recorded["contact"]["k"] == 330.0 and recorded["name"] == "paper"
    assert load_scenario(str(tmp_path / "bag" / "scenario.yaml")).contact.k == 330.0


def test_run_graph_namespace_moves_every_node_and_private_clock_remaps_clock():
    default = run_graph.node_arguments(run_graph.parse_args([]), "/s.yaml", "paper", 5.0, "/out", "bag")
    for name, ros_args in default.items():
        pairs = list(zip(ros_args[::2], ros_args[1::2], strict=True))
        assert ("-r", "__ns:=/uvms") in pairs, name
        assert (
            not any(v.startswith("/clock:=") for _, v in pairs)
            and ("-p", "parameter_services:=false") not in pairs
        )
    args = run_graph.parse_args(["--namespace", "robot2/", "--private-clock", "--no-parameter-services"])
    assert args.namespace == "/robot2"
    moved = run_graph.node_arguments(args, "/s.yaml", "paper", 5.0, "/out", "bag")
    assert set(moved) == {"recorder", "kinematic_cbf", "dynamic_cbf", "simulator", "scene_publisher"}
    for name, ros_args in moved.items():
        pairs = list(zip(ros_args[::2], ros_args[1::2], strict=True))
        assert ("-r", "__ns:=/robot2") in pairs and ("-r", "/clock:=/robot2/clock") in pairs, name
        assert ("-p", "parameter_services:=false") in pairs, name
    assert "--namespace" in _usage_error(["--namespace", "9bad"])
    assert "needs a --namespace" in _usage_error(["--namespace", "/", "--private-clock"])


def test_shared_domain_holders_coexist_and_exclude_exclusive_ones(tmp_path, monkeypatch):
    from uvms_bringup import domain as domains

    monkeypatch.setattr(domains, "LOCK_DIR", tmp_path)
    with exclusive_domain(7, shared=True), exclusive_domain(7, shared=True):  # two graphs, one domain
        with pytest.raises(domains.DomainBusyError):
            with exclusive_domain(7):
                pass
    with exclusive_domain(7):
        with pytest.raises(domains.DomainBusyError, match="exclusively"):
            with exclusive_domain(7, shared=True):
                pass
    assert "needs --domain-id" in _usage_error(["--shared-domain"])
