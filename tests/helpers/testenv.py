"""Paths shared by the integration tests and their helper scripts."""

import pathlib

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO_DIR = REPO_ROOT / "ros2_ws" / "src" / "uvms_scenario" / "scenarios"
