"""Ablation through the whole tool chain (run_graph -> bag -> analyze): the harder scenario stays
inside its bounds with the CBF layers on and leaves them with the layers off, judged from the
recording. Shows that the bag-based safety check of the paper scenario can fail."""

import json
import subprocess
import sys

import numpy as np
import pytest
from graph_harness import read_bag

DURATION_S = 14.0  # headless, paper_hard without CBF leaves the e_y bound at t = 6.3 s
OFF = ["--switch", "kinematic_cbf=false", "--switch", "velocity_cbf=false", "--switch", "energy_cbf=false"]


def run_graph(tmp_path, name, extra):
    cmd = [
        sys.executable,
        "-m",
        "uvms_bringup.run_graph",
        "--scenario",
        "paper_hard",
        "--duration",
        str(DURATION_S),
        "--output-dir",
        str(tmp_path),
        "--bag-name",
        name,
        "--analyze",
        "--quiet",
        "--lockstep",
    ]
    run = subprocess.run(cmd + extra, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    bag = tmp_path / name
    return json.loads((bag / "report.json").read_text()), read_bag(bag)


def position_error_ratio(topics):
    """Largest |e_y|, |e_z| over their bounds in the controller statuses (noise-free state)."""
    r = []
    for _, m in topics["/uvms/controller_status"]:
        for i in (1, 2):
            r.append(m.e[i] / m.e_upper[i] if m.e[i] >= 0 else -m.e[i] / m.e_lower[i])
    return max(r)


@pytest.mark.parametrize("name,extra,safe", [("cbf_on", [], True), ("cbf_off", OFF, False)])
def test_paper_hard_ablation_from_the_recording(tmp_path, name, extra, safe):
    report, topics = run_graph(tmp_path, name, extra)
    status = [m for _, m in topics["/uvms/controller_status"]]
    assert all(
        m.kinematic_cbf_enabled is safe and m.velocity_cbf_enabled is safe and m.energy_cbf_enabled is safe
        for m in status
    )
    ratio = position_error_ratio(topics)
    f = np.array([m.f for _, m in topics["/uvms/contact_true"]])
    assert f.min() >= 0.2 and f.max() <= 1.8
    if safe:
        assert ratio < 1.0, ratio
        assert report["safe"] is True, report["unsafe_reasons"]
    else:
        assert ratio > 1.2, ratio  # the e_y bound is clearly left
        assert report["safe"] is False
        assert any("max_error_ratio" in r for r in report["unsafe_reasons"])
