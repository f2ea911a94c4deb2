"""A v2 scenario through the whole graph (run_graph -> bag -> analyze): the kinematic node follows the
time-varying f_d profile of breathing_force, and the analysis judges the recorded force against f_d(t)."""

import json
import subprocess
import sys

import numpy as np
from graph_harness import read_bag, stamp

from uvms_ros_common import topics
from uvms_scenario.scenario import load_scenario

DURATION_S = 15.0


def test_breathing_force_through_the_graph(tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "uvms_bringup.run_graph",
        "--scenario",
        "breathing_force",
        "--duration",
        str(DURATION_S),
        "--output-dir",
        str(tmp_path),
        "--bag-name",
        "bag",
        "--analyze",
        "--quiet",
        "--lockstep",
    ]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    bag = tmp_path / "bag"
    report = json.loads((bag / "report.json").read_text())
    data = read_bag(bag)
    profile = load_scenario("breathing_force").force.f_d
    ks = [m for _, m in data[topics.absolute(topics.KINEMATIC_STATUS)]]
    t = np.array([stamp(m.header.stamp) for m in ks])
    f_desired = np.array([m.f_desired for m in ks])
    assert np.ptp(f_desired) > 0.15  # 15 s of a 21 s period: the reference moved
    assert np.allclose(f_desired, profile.values(t)[0], atol=1e-12)  # the node used f_d(t) of the file
    # the analysis judged against the same profile: its range over the run, and the verdict
    assert report["f_d_min_N"] < report["f_d_max_N"]
    assert report["f_d_max_N"] - report["f_d_min_N"] > 0.15
    assert report["safe"] is True, report.get("unsafe_reasons")
    assert report["k_outside_range"] is False
