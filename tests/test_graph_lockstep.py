"""Lockstep: a node-graph run whose recorded tau equals, cycle by cycle, the headless run of the same
scenario and seed (the same core, the same plant, the same noise sequence), independent of machine load."""

import subprocess
import sys

import numpy as np
from graph_harness import read_bag, stamp

from uvms_headless.loop import run_headless
from uvms_ros_common import topics
from uvms_scenario.scenario import load_scenario

DURATION_S = 5.0


def test_lockstep_graph_tau_equals_the_headless_run(tmp_path):
    check_lockstep_run_equals_headless(tmp_path)


def test_composed_lockstep_graph_tau_equals_the_headless_run(tmp_path):
    """run_graph --composed: the same nodes in one process with one executor compute the same tau."""
    check_lockstep_run_equals_headless(tmp_path, "--composed")
    assert (tmp_path / "bag" / "logs" / "composed.log").is_file()  # it was the one-process graph
    assert not (tmp_path / "bag" / "logs" / "simulator.log").exists()


def check_lockstep_run_equals_headless(tmp_path, *extra):
    cmd = [
        sys.executable,
        "-m",
        "uvms_bringup.run_graph",
        "--scenario",
        "paper",
        "--duration",
        str(DURATION_S),
        "--output-dir",
        str(tmp_path),
        "--bag-name",
        "bag",
        "--quiet",
        "--lockstep",
        "--sim-param",
        "lockstep_timeout:=5.0",  # a stall of the machine up to 5 s wall does not change the run
        *extra,
    ]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    data = read_bag(tmp_path / "bag")
    recorded = {
        int(round(stamp(m.header.stamp) * 100)): np.array(m.tau) for _, m in data[topics.absolute(topics.TAU)]
    }
    ts = run_headless(load_scenario("paper"), duration=DURATION_S)
    ticks = [int(round(t * 100)) for t in ts.t]
    status = [m for _, m in data[topics.absolute(topics.SIM_STATUS)]]
    missing = sorted(set(ticks) - set(recorded))
    assert not missing, (
        f"no recorded tau for periods {missing[:10]}...; timeouts {status[-1].lockstep_timeouts}"
    )
    diff = max(float(np.max(np.abs(recorded[k] - ts.tau[i]))) for i, k in enumerate(ticks))
    assert diff <= 1e-9, (diff, status[-1].lockstep_timeouts)  # measured 5e-14 (quaternion normalisation)
    assert status[-1].lockstep and status[-1].lockstep_timeouts == 0
