"""Smoke test of the built workspace: every package is installed and indexed, every uvms_msgs type
crosses between two separate processes on an isolated domain with every field intact."""

import json
import pathlib
import subprocess
import sys

import pytest
from ament_index_python.packages import get_package_prefix
from testenv import REPO_ROOT

HELPER = REPO_ROOT / "tests" / "helpers" / "msg_roundtrip.py"
PACKAGES = [
    "uvms_msgs",
    "uvms_model",
    "uvms_sim",
    "uvms_cbf_control",
    "uvms_bringup",
    "uvms_viz",
    "uvms_analysis",
    "uvms_headless",
    "uvms_campaign",
]


@pytest.mark.parametrize("package", PACKAGES)
def test_package_is_built_and_indexed(package):
    prefix = get_package_prefix(package)
    assert (REPO_ROOT / "ros2_ws" / "install" / package).resolve() == pathlib.Path(prefix).resolve()


def test_every_uvms_msgs_type_round_trips_between_processes(ros_env):
    from msg_roundtrip import reference_samples, to_plain

    expected = {topic: to_plain(msg) for topic, msg in reference_samples().items()}

    pub = subprocess.Popen(
        [sys.executable, str(HELPER), "pub"],
        env=ros_env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        sub = subprocess.run(
            [sys.executable, str(HELPER), "sub"], env=ros_env, capture_output=True, text=True, timeout=60
        )
    finally:
        pub.terminate()
        pub.wait(timeout=10)
    lines = [json.loads(line) for line in sub.stdout.splitlines() if line.startswith("{")]
    got = {line["topic"]: line["fields"] for line in lines}
    assert set(got) == set(expected), f"missing topics {set(expected) - set(got)}; stderr: {sub.stderr}"
    for topic, fields in expected.items():
        assert got[topic] == fields, topic
    assert {line["type"] for line in lines} == {
        "ReferenceVelocity",
        "GeneralizedForce",
        "KinematicStatus",
        "ControllerStatus",
        "ContactState",
        "SimStatus",
    }
